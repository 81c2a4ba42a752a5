#!/usr/bin/env bash
# Soak and fault test of bearing-server (issue 7, item 3): bash bench/soak.sh [SECONDS]
#   SECONDS: the open-loop load phase (default 180); the whole run takes about SECONDS + 70 s
#   (references ~20 s, capacity and warm-up 2 x 10 s, idle pause, SIGTERM phase).
# Builds the release server, then runs bench/soak.py (Python 3 standard library only, no venv):
# references from an unloaded --no-cache server, a mixed load of solves, sweeps (read to the
# end or dropped mid-stream), fits, spectra, tiny-timeout and bad requests at twice the
# measured capacity, then the checks (answers equal to the references or 503/504, 4xx naming
# the field, no connection errors, gauges back to 0, RSS bound, no panics in the log) and
# SIGTERM during sweeps. Exits non-zero on any violation. Loopback only; logs in target/soak/.
# More knobs: python3 bench/soak.py --help.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_ARG=${1:-180}
cargo build --release --locked --bin bearing-server >/dev/null 2>&1 ||
    cargo build --release --locked --bin bearing-server
exec python3 bench/soak.py --duration "$SECONDS_ARG" "${@:2}"
