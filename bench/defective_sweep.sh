#!/usr/bin/env bash
# The defective sweep's cost (issue 14): the study's defective 6312, 1000→6000 rpm at 10 rpm,
# up and down, as a whole `bearing sweep --local` process, at K = 8 (the default) and with
# `--truncation-tolerance 1e-3` (K raised per point until the truncation estimate is ≤ 1e-3),
# split 1000→2000 / 2000→6000; then how many points each K answered and the largest estimate.
# Prints user CPU seconds (load-independent up to cache effects) and wall seconds.
#
# Knobs (env): BIN (a prebuilt `bearing`, default target/release/bearing after a build),
# TOL (1e-3), THREADS (the sweep's `--threads`; default the CLI's, the cores), CALLGRIND=1 also counts instructions of the 1000→1200 rpm part under
# valgrind --tool=callgrind (the figure that does not move with the machine's load; slow).
set -euo pipefail
cd "$(dirname "$0")/.."
TOL=${TOL:-1e-3}
if [ -z "${BIN:-}" ]; then
    cargo build --release --locked --bin bearing >/dev/null 2>&1
    BIN=target/release/bearing
fi
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

run() { # name from to extra...
    local name=$1 from=$2 to=$3
    shift 3
    /usr/bin/time -f "%U %e" -o "$OUT/$name.time" \
        "$BIN" sweep --local --from "$from" --to "$to" --step 10 --direction up_down --defect --json \
        ${THREADS:+--threads "$THREADS"} "$@" \
        >"$OUT/$name.ndjson"
    read -r user wall <"$OUT/$name.time"
    printf '%-28s %7s s user  %7s s wall\n' "$name" "$user" "$wall"
}

echo "defective 6312, 10 rpm steps, up_down ($(nproc) cores, load $(cut -d' ' -f1 /proc/loadavg))"
run "K=8 1000-6000" 1000 6000
run "K=8 1000-2000" 1000 2000
run "K=8 2000-6000" 2000 6000
run "tol=$TOL 1000-6000" 1000 6000 --truncation-tolerance "$TOL"

python3 - "$OUT/K=8 1000-6000.ndjson" "$OUT/tol=$TOL 1000-6000.ndjson" <<'EOF'
import json, sys
from collections import Counter
for path in sys.argv[1:]:
    pts = [json.loads(l) for l in open(path)][:-1]
    conv = [p for p in pts if p["converged"] and p.get("truncation_estimate") is not None]
    worst = max(p["truncation_estimate"] for p in conv)
    ks = Counter(p["harmonics"] for p in pts)
    print(f"{path.split('/')[-1]:34} points {len(pts)}, largest estimate {worst:.2e}, "
          f"attractor points {sum(1 for p in pts if p.get('attractor'))}, K used {dict(sorted(ks.items()))}")
EOF

if [ "${CALLGRIND:-0}" = 1 ]; then
    valgrind --tool=callgrind --callgrind-out-file="$OUT/cg.out" \
        "$BIN" sweep --local --from 1000 --to 1200 --step 10 --direction up_down --defect --json \
        >/dev/null 2>"$OUT/cg.err"
    grep -o 'Collected : [0-9]*' "$OUT/cg.err" | sed 's/Collected :/callgrind 1000-1200 instructions:/'
fi
