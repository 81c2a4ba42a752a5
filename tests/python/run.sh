#!/usr/bin/env bash
# The Python gRPC client test: a venv under target/ with the pinned requirements (from PyPI),
# the release bearing-server, then pytest (stubs are generated from proto/ by conftest.py).
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV=target/py-venv
if [ ! -x "$VENV/bin/pip" ]; then
    rm -rf "$VENV"
    if ! python3 -m venv "$VENV"; then
        # Debian's system Python keeps venv/ensurepip in a separate package.
        rm -rf "$VENV"
        apt-get install -y python3-venv >/dev/null 2>&1 \
            || { apt-get update >/dev/null && apt-get install -y python3-venv >/dev/null; }
        python3 -m venv "$VENV"
    fi
fi
"$VENV/bin/pip" install --quiet --disable-pip-version-check -r tests/python/requirements.txt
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
