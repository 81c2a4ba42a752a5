#!/usr/bin/env bash
# The project's test command (README "Test"): everything the tests need is set up here.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --locked
# The Python gRPC client (a venv under target/, packages from PyPI, stubs from proto/).
bash tests/python/run.sh
