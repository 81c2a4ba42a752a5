#!/usr/bin/env bash
# The Python gRPC client test: a venv under target/ with the pinned requirements (from PyPI),
# the release bearing-server, then pytest (stubs are generated from proto/ by conftest.py).
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV=target/py-venv
bash tests/venv.sh "$VENV" tests/python/requirements.txt
cargo build --release --locked --bin bearing-server
set +e
"$VENV/bin/python" -m pytest -q -p no:cacheprovider tests/python
rc=$?
set -e
case $rc in
    0) ;;
    5) echo "tests/python: pytest collected no tests" >&2; exit 1 ;;
    *) echo "tests/python: pytest failed (exit $rc)" >&2; exit "$rc" ;;
esac
