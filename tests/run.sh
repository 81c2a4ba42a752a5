#!/usr/bin/env bash
# The project's test command (README "Test"): everything the tests need is set up here.
set -euo pipefail
cd "$(dirname "$0")/.."
# The container image's build step (docker/Dockerfile) is this same command, so a green run
# means the image's build works; the tests below reuse its artifacts.
cargo build --release --locked --bin bearing-server --bin bearing
cargo test --release --locked
# The Python gRPC client (a venv under target/, packages from PyPI, stubs from proto/).
bash tests/python/run.sh
# A short soak/fault run (bench/soak.sh; the full one is 180 s): mixed load at twice the
# server's capacity with dropped streams, timeouts and bad requests, then SIGTERM mid-sweep.
bash bench/soak.sh 30
# Schema-driven API tests: schemathesis (a venv under target/) against the live server's /openapi.json.
bash tests/schemathesis/run.sh
# The dashboard (GET /) in headless chromium (selenium in a venv under target/; Debian's
# chromium and chromium-driver installed when missing): the sweep stream drawn as it arrives,
# Stop, one speed's orbit and spectrum, a bad field's message, cross-origin with and without
# --cors-origin, no console errors; screenshots in target/browser/.
bash tests/browser/run.sh
