#!/usr/bin/env bash
# Issue 14's server figure: POST /v1/solve with the cache off and a different speed on every
# request (the defective 6312 at 4000..4110 rpm, HB K = 8, N = 1024: every request is a cold
# solve), against the engine's own solve rate on the same core. The server (one worker, one
# I/O thread) is pinned to core $SERVER_CORE and the load generator (wrk) to core $LOAD_CORE,
# so the generator's CPU does not count against the server; the engine's rate is
# `bearing solve --local --repeat` pinned to the server's core. Then exact cache hits (the same
# request every time, cache on) on the same pinning: their p50.
#
# Prints the engine's median and rate, the server's rate, p50 and p99, and the ratio.
# Knobs (env): DURATION (10s), CONNS (4; wrk connections), PORT (18091), SERVER_CORE (1),
# LOAD_CORE (0), IO_THREADS (1; the server's --io-threads), INLINE_SOLVES (0; 1 adds
# --inline-solves: a solve runs on the I/O thread that received it, no hand-off to the solve
# thread), BIN_DIR (target/release; built first when it is the default), RUST_LOG (warn: the
# per-request log line is not what is measured here).
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=${DURATION:-10s}
CONNS=${CONNS:-4}
PORT=${PORT:-18091}
SERVER_CORE=${SERVER_CORE:-1}
LOAD_CORE=${LOAD_CORE:-0}
IO_THREADS=${IO_THREADS:-1}
INLINE_SOLVES=${INLINE_SOLVES:-0}
BIN_DIR=${BIN_DIR:-target/release}
export RUST_LOG=${RUST_LOG:-warn}
command -v wrk >/dev/null || { echo "needs wrk (apt-get install -y wrk)" >&2; exit 1; }
if [ "$BIN_DIR" = target/release ]; then
    cargo build --release --locked --bin bearing --bin bearing-server >/dev/null 2>&1
fi

# cpu_s PID -> user + system CPU seconds of the process so far
cpu_s() { python3 -c "import os,sys; f=open('/proc/$1/stat').read().rsplit(')',1)[1].split(); print((int(f[11])+int(f[12]))/os.sysconf('SC_CLK_TCK'))"; }
# The engine: its median per solve, its rate over the wall clock and over its own CPU time.
REPEAT=${REPEAT:-3000}
t0=$(date +%s.%N)
ejson=$(taskset -c "$SERVER_CORE" "$BIN_DIR/bearing" solve --local --rpm 4055 --defect --repeat "$REPEAT" --json)
t1=$(date +%s.%N)
engine=$(echo "$ejson" | python3 -c 'import json,sys; print(json.load(sys.stdin)["timing"]["median_us"])')
engine_wall=$(python3 -c "print(($t1 - $t0) / $REPEAT * 1e6)")
engine_cpu=$( { /usr/bin/time -f "%U %S" taskset -c "$SERVER_CORE" "$BIN_DIR/bearing" solve --local --rpm 4055 \
    --defect --repeat "$REPEAT" >/dev/null; } 2>&1 | tail -1 | python3 -c "import sys; u,s=map(float,sys.stdin.read().split()); print((u+s)/$REPEAT*1e6)")

SERVER_BIN=$BIN_DIR/bearing-server
SERVER_LOG=/tmp/bearing-throughput-server.log
SERVER_PREFIX=(taskset -c "$SERVER_CORE")
# shellcheck source=bench/server_lib.sh
. bench/server_lib.sh
# The server: one worker and one I/O thread (by default), on its own core.
SERVER_ARGS=(--workers 1 --io-threads "$IO_THREADS")
if [ "$INLINE_SOLVES" = 1 ]; then SERVER_ARGS+=(--inline-solves); fi

# run_wrk VARY CONNS -> "rps p50_us p99_us non200 n"
run_wrk() {
    VARY=$1 taskset -c "$LOAD_CORE" wrk -t1 -c"$2" -d"$DURATION" --latency -s bench/solve.lua \
        "http://127.0.0.1:$PORT/v1/solve" | parse_wrk
}

start_server "${SERVER_ARGS[@]}" --no-cache
c0=$(cpu_s "$server_pid")
read -r off_rps off_p50 off_p99 off_bad off_n < <(run_wrk 1 "$CONNS")
c1=$(cpu_s "$server_pid")
server_cpu=$(python3 -c "print(($c1 - $c0) / $off_n * 1e6)")
stop_server

start_server "${SERVER_ARGS[@]}"
curl -s -o /dev/null -XPOST "http://127.0.0.1:$PORT/v1/solve" -H 'content-type: application/json' \
    -d '{"speed_rpm": 4055.0, "model": {"defect": {}}}'
read -r hit_rps hit_p50 hit_p99 hit_bad _ < <(run_wrk 0 1)
stop_server

echo "bearing-server throughput: POST /v1/solve, defective 6312 ~4055 rpm (HB K=8 N=1024)"
echo "server on core $SERVER_CORE (${SERVER_ARGS[*]}), wrk -t1 on core $LOAD_CORE, $DURATION; load average $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$engine" "$engine_wall" "$engine_cpu" "$server_cpu" "$off_rps" "$off_p50" "$off_p99" "$off_bad" \
    "$hit_rps" "$hit_p50" "$hit_p99" "$hit_bad" "$CONNS" <<'PY'
import sys
e, ew, ec, sc = map(float, sys.argv[1:5])
orps, op50, op99, obad, hrps, hp50, hp99, hbad, conns = sys.argv[5:]
print(f"engine on core {sys.argv[0] and ''}(bearing solve --local --repeat): median {e:.1f} us, "
      f"wall {ew:.1f} us, CPU {ec:.1f} us per solve -> {1e6 / ew:.0f} solves/s (wall)")
print(f"cache off, varied speeds, {conns} conns: {orps} req/s, p50 {op50} us, p99 {op99} us, "
      f"non-200 {obad}; server CPU {sc:.1f} us per request")
print(f"exact cache hits, 1 conn: {hrps} req/s, p50 {hp50} us, p99 {hp99} us, non-200 {hbad}")
print(f"ratio server / engine, cache off: {float(orps) * ew / 1e6 * 100:.0f} % by wall-clock rate, "
      f"{ec / sc * 100:.0f} % by CPU time per solve (the load-independent one on a busy machine)")
PY
