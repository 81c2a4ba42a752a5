#!/usr/bin/env bash
# A Python venv with pinned requirements (from PyPI), shared by the Python test scripts:
#   bash tests/venv.sh VENV REQUIREMENTS.txt
# Creates VENV when it has no pip (installing Debian's python3-venv when the system Python
# lacks venv/ensurepip), then installs REQUIREMENTS.txt into it.
set -euo pipefail
VENV=${1:?usage: tests/venv.sh VENV REQUIREMENTS}
REQ=${2:?usage: tests/venv.sh VENV REQUIREMENTS}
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
"$VENV/bin/pip" install --quiet --disable-pip-version-check -r "$REQ"
