#!/usr/bin/env bash
# Instructions per d = 1 solve and per healthy sweep (issue 14), counted by
# valgrind --tool=callgrind: the figures that do not move with this VM's load or its drift.
# Criterion's wall clock for the same binary moved by up to 9 % between runs minutes apart
# on an idle machine (README, eleventh round), more than most changes it is meant to show.
#
# Per solve: the defective 4055 rpm case (K = 8, N = 1024) cold, warm from the 4045 rpm
# neighbour, and warm from the neighbour's first-order predictor (`slope`, the server cache's
# start), each as the difference of `benches/solve_profile.rs` run with 30 and with 10
# repeats, divided by 20 (set-up and the neighbour's own solve cancel). Then the whole
# `bearing sweep --local --from 1500 --to 6000 --step 10` process, and the whole
# `bearing attractor --local --defect --rpm 1510` process (a torus: 488 transient periods and
# the 128-period window with λ1, all DOP5 integration; the defective sweep's largest cost).
#
# Knobs (env): SP (a prebuilt solve_profile bench binary), BIN (a prebuilt `bearing`); both
# default to a build of this checkout. To compare two commits, build each and pass its
# binaries. Needs valgrind (Debian package `valgrind`); about two minutes once built.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "valgrind is not installed (apt-get install valgrind)" >&2; exit 2; }
if [ -z "${SP:-}" ]; then
    SP=$(cargo bench --locked --bench solve_profile --no-run 2>&1 |
        sed -n 's/.*Executable .*(\(.*\)).*/\1/p' | tail -1)
fi
if [ -z "${BIN:-}" ]; then
    cargo build --release --locked --bin bearing >/dev/null 2>&1
    BIN=target/release/bearing
fi
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

count() { # output file, command...
    local out=$1
    shift
    valgrind --tool=callgrind --callgrind-out-file="$out" "$@" >/dev/null 2>"$out.err"
    sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$out.err"
}

echo "instructions (callgrind), $SP and $BIN"
for mode in cold warm slope; do
    a=$(count "$OUT/$mode.10" "$SP" "$mode" 10)
    b=$(count "$OUT/$mode.30" "$SP" "$mode" 30)
    printf 'defective 4055 rpm solve, %-5s  %9d per solve\n' "$mode" $(((b - a) / 20))
done
s=$(count "$OUT/sweep" "$BIN" sweep --local --from 1500 --to 6000 --step 10)
printf 'healthy sweep 1500-6000 rpm step 10 %9d (%d per point of 451)\n' "$s" $((s / 451))
a=$(count "$OUT/attractor" "$BIN" attractor --local --defect --rpm 1510)
printf 'defective 1510 rpm characterisation %9d\n' "$a"
