#!/usr/bin/env bash
# Sequential unary latency, the way a lab's script calls the server: N `Solve` calls (cache off,
# a different speed each: every one a cold solve) and N `Frequencies` calls from Python's grpcio
# (the venv and stubs of tests/python), then the CLI's remote solve over gRPC and over REST
# (`bearing solve --server … --repeat N`). One request at a time, so what a request waits for
# (e.g. a delayed ACK) is in its latency, not hidden by a busy connection. Prints the medians.
# The server (one worker, one I/O thread) is pinned to $SERVER_CORE, the clients to
# $CLIENT_CORE. Knobs (env): N (200), PORT (18093), SERVER_CORE (1), CLIENT_CORE (0),
# BIN_DIR (target/release; built first when it is the default).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${N:-200}
PORT=${PORT:-18093}
SERVER_CORE=${SERVER_CORE:-1}
CLIENT_CORE=${CLIENT_CORE:-0}
BIN_DIR=${BIN_DIR:-target/release}
export RUST_LOG=${RUST_LOG:-warn}
if [ "$BIN_DIR" = target/release ]; then
    cargo build --release --locked --bin bearing --bin bearing-server >/dev/null 2>&1
fi
VENV=target/py-venv
bash tests/venv.sh "$VENV" tests/python/requirements.txt
SERVER_BIN=$BIN_DIR/bearing-server
SERVER_LOG=/tmp/bearing-grpc-latency-server.log
SERVER_PREFIX=(taskset -c "$SERVER_CORE")
# shellcheck source=bench/server_lib.sh
. bench/server_lib.sh
start_server --workers 1 --io-threads 1 --no-cache
echo "sequential unary requests, server on core $SERVER_CORE, clients on core $CLIENT_CORE, load average $(cut -d' ' -f1-3 /proc/loadavg)"
taskset -c "$CLIENT_CORE" "$VENV/bin/python" - "127.0.0.1:$PORT" "$N" <<'PY'
import statistics, sys, time
sys.path.insert(0, "tests/python")
from conftest import _generate_stubs  # the stubs the gRPC client tests use

sys.path.insert(0, str(_generate_stubs()))
import grpc
from bearing.v1 import bearing_pb2 as pb, bearing_pb2_grpc as rpc

addr, n = sys.argv[1], int(sys.argv[2])
stub = rpc.BearingDynamicsStub(grpc.insecure_channel(addr))
stub.Frequencies(pb.FrequenciesRequest(speed_rpm=4000))  # connect
for name, call in [
    ("Solve (default model, cold)", lambda i: stub.Solve(pb.SolveRequest(speed_rpm=4000 + i, model=pb.Model()))),
    ("Frequencies", lambda i: stub.Frequencies(pb.FrequenciesRequest(speed_rpm=4000 + i))),
]:
    ts = []
    for i in range(n):
        t = time.perf_counter()
        call(i)
        ts.append(time.perf_counter() - t)
    print(f"python grpcio {name}: median {statistics.median(ts) * 1e6:.0f} us, min {min(ts) * 1e6:.0f} us over {n}")
PY
for scheme in grpc http; do
    line=$(taskset -c "$CLIENT_CORE" "$BIN_DIR/bearing" solve --server "$scheme://127.0.0.1:$PORT" \
        --model outer --rpm 4055 --repeat "$N" | tail -1)
    echo "bearing solve --server $scheme://… --model outer --rpm 4055 --repeat $N: $line"
done
