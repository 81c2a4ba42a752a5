#!/usr/bin/env bash
# The project's test command (README "Test"): everything the tests need is set up here.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --locked
