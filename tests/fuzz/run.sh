#!/usr/bin/env bash
# A bounded fuzzing run: each target in turn (one libFuzzer process at a time) for SECONDS,
# on a working corpus under tests/fuzz/work/ seeded from the committed tests/fuzz/corpus/.
# Needs cargo-fuzz (`cargo install cargo-fuzz --locked`); runs on the stable toolchain with
# `--sanitizer none` (libFuzzer's coverage guidance, no ASan, which would need nightly).
#   bash tests/fuzz/run.sh SECONDS [TARGET...]        # targets: request engine csv (default all)
#   MERGE=1 bash tests/fuzz/run.sh SECONDS TARGET     # then minimise the working corpus into
#                                                     # tests/fuzz/corpus/TARGET (set cover;
#                                                     # `regression-*` files are kept)
# A finding is written to tests/fuzz/artifacts/TARGET/ and the script exits non-zero; replay it
# with `cargo fuzz run --fuzz-dir tests/fuzz -s none TARGET FILE`, then add it to the corpus.
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${1:?usage: tests/fuzz/run.sh SECONDS [TARGET...]}
shift
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(request engine csv)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
fuzz=(cargo fuzz run --fuzz-dir tests/fuzz -s none --target-dir target)
for t in "${targets[@]}"; do
  dict=()
  [ -f "tests/fuzz/$t.dict" ] && dict=("-dict=tests/fuzz/$t.dict")
  mkdir -p "tests/fuzz/work/$t"
  cp -n "tests/fuzz/corpus/$t/"* "tests/fuzz/work/$t/"
  # -timeout: an input running over 10 s is a finding (a hang); -rss_limit_mb: so is 2 GB.
  "${fuzz[@]}" "$t" "tests/fuzz/work/$t" -- -max_total_time="$secs" -timeout=10 \
    -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 "${dict[@]}"
  if [ "${MERGE:-0}" = 1 ]; then
    rm -rf "tests/fuzz/work/$t.min" && mkdir -p "tests/fuzz/work/$t.min"
    "${fuzz[@]}" "$t" "tests/fuzz/work/$t.min" "tests/fuzz/work/$t" -- -set_cover_merge=1 \
      -timeout=10 -rss_limit_mb=2048 -max_len=4096
    # The regressions (inputs of fixed findings, `regression-*`) stay whatever their coverage.
    find "tests/fuzz/corpus/$t" -type f ! -name 'regression-*' -delete
    cp "tests/fuzz/work/$t.min/"* "tests/fuzz/corpus/$t/"
    echo "tests/fuzz/corpus/$t: $(ls "tests/fuzz/corpus/$t" | wc -l) files"
  fi
done
