#!/usr/bin/env bash
# Load benchmark of POST /v1/solve (the issue's "Must show"): throughput and p50/p99 latency
#   1. cache off (--no-cache), a different speed on every request: every request is a solve,
#      on all the cores (--workers = cores) and on one (--workers 1, the other core left to the
#      network side and the load generator);
#   2. exact cache hits (the same request every time, after one warm-up);
#   3. cache on, a different speed on every request (warm starts from the nearest neighbour);
# beside the engine's own solve rate on the same machine (the CLI's --repeat timing: one
# thread, and one process per core at once). The request is the study's defective 6312 at
# ~4055 rpm (K = 8, N = 1024, HB). The load generator (wrk) runs on the same cores.
#
# Loopback only; bounded in time. Knobs (env): DURATION (10s), CONNS (8, for solves),
# HIT_CONNS (4), THREADS (1), PORT (18089), RUST_LOG (server log filter, default info as
# deployed).
# Needs wrk (Debian's `wrk`; installed here with apt-get when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=${DURATION:-10s}
CONNS=${CONNS:-8}
HIT_CONNS=${HIT_CONNS:-4}
THREADS=${THREADS:-1}
PORT=${PORT:-18089}
CORES=$(nproc)
export RUST_LOG=${RUST_LOG:-info}

if ! command -v wrk >/dev/null; then
    apt-get install -y wrk >/dev/null 2>&1 || { apt-get update >/dev/null && apt-get install -y wrk >/dev/null; }
fi
cargo build --release --locked --bin bearing --bin bearing-server >/dev/null 2>&1

median_us() { python3 -c 'import json,sys; print(json.load(sys.stdin)["timing"]["median_us"])'; }
ENGINE="target/release/bearing solve --local --rpm 4055 --defect --repeat 3000 --json"
one=$($ENGINE | median_us)
# One engine per core, all at once.
tmp=$(mktemp -d)
pids=()
for i in $(seq "$CORES"); do
    $ENGINE | median_us >"$tmp/$i" &
    pids+=($!)
done
wait "${pids[@]}"
engineN=$(cat "$tmp"/* | python3 -c 'import sys; print(sum(1e6 / float(l) for l in sys.stdin))')
allN=$(cat "$tmp"/* | tr '\n' ' ')
rm -rf "$tmp"
engine1=$(python3 -c "print(1e6/$one)")

# shellcheck source=bench/server_lib.sh
. bench/server_lib.sh

# run_wrk VARY CONNS; wrk output -> "rps p50_us p99_us non200 n"
run_wrk() {
    local out
    out=$(VARY=$1 wrk -t"$THREADS" -c"$2" -d"$DURATION" --latency -s bench/solve.lua "http://127.0.0.1:$PORT/v1/solve")
    echo "$out" >>/tmp/bearing-bench-wrk.log
    echo "$out" | parse_wrk
}
: >/tmp/bearing-bench-wrk.log

start_server --no-cache
read -r off_rps off_p50 off_p99 off_bad _ < <(run_wrk 1 "$CONNS")
stop_server

start_server --no-cache --workers 1
read -r one_rps one_p50 one_p99 one_bad _ < <(run_wrk 1 "$CONNS")
stop_server

start_server
curl -s -o /dev/null -XPOST "http://127.0.0.1:$PORT/v1/solve" -H 'content-type: application/json' \
    -d '{"speed_rpm": 4055.0, "model": {"defect": {}}}'
read -r hit_rps hit_p50 hit_p99 hit_bad _ < <(run_wrk 0 "$HIT_CONNS")
stop_server

start_server
read -r warm_rps warm_p50 warm_p99 warm_bad _ < <(run_wrk 1 "$CONNS")
stop_server

echo
echo "bearing-server load benchmark: POST /v1/solve, defective 6312 at ~4055 rpm (HB, K=8, N=1024)"
echo "machine: $CORES cores; wrk -t$THREADS -d$DURATION on the same machine; server RUST_LOG=$RUST_LOG"
printf "engine, 1 thread:        median %.1f us/solve -> %.0f solves/s\n" "$one" "$engine1"
printf "engine, %d procs at once: medians %s us -> %.0f solves/s\n" "$CORES" "$allN" "$engineN"
printf "%-40s %6s %9s %9s %9s %8s\n" "scenario" "conns" "req/s" "p50 [us]" "p99 [us]" "non-200"
row() { printf "%-40s %6s %9s %9s %9s %8s\n" "$@"; }
row "cache off, --workers $CORES, varied speeds" "$CONNS" "$off_rps" "$off_p50" "$off_p99" "$off_bad"
row "cache off, --workers 1, varied speeds" "$CONNS" "$one_rps" "$one_p50" "$one_p99" "$one_bad"
row "exact cache hits" "$HIT_CONNS" "$hit_rps" "$hit_p50" "$hit_p99" "$hit_bad"
row "cache on, varied speeds (warm starts)" "$CONNS" "$warm_rps" "$warm_p50" "$warm_p99" "$warm_bad"
python3 - "$off_rps" "$engineN" "$one_rps" "$engine1" <<'PY'
import sys
off, eN, one, e1 = map(float, sys.argv[1:])
print(f"cache off, all cores / engine on all cores: {off / eN * 100:.0f} %")
print(f"cache off, 1 worker / engine on 1 thread:   {one / e1 * 100:.0f} %")
PY
