#!/usr/bin/env bash
# The dashboard in a real browser (tests/browser/test_dashboard.py): Debian's chromium and
# chromium-driver (installed with apt-get when missing), selenium pinned in requirements.txt in
# a venv under target/. Starts two servers from the already-built target/release/bearing-server
# (tests/run.sh builds it): the API under test, which allows the second one's origin with
# --cors-origin, and a second one without it (the other origin, whose own API the page must
# fail to reach). Screenshots of every view go to target/browser/. Fails on any failed check
# or a panic in a server's log.
set -euo pipefail
cd "$(dirname "$0")/../.."
HERE=tests/browser
VENV=target/browser-venv
BIN=target/release/bearing-server
OUT=target/browser
[ -x "$BIN" ] || { echo "$HERE: $BIN is missing (tests/run.sh builds it)" >&2; exit 1; }
if [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; then
    apt-get update >/dev/null
    apt-get install -y chromium chromium-driver >/dev/null
fi
bash tests/venv.sh "$VENV" "$HERE/requirements.txt"
rm -rf "$OUT"
mkdir -p "$OUT"
free_port() {
    "$VENV/bin/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
API_PORT=$(free_port)
PAGE_PORT=$(free_port)
while [ "$PAGE_PORT" = "$API_PORT" ]; do PAGE_PORT=$(free_port); done
API="http://127.0.0.1:$API_PORT"
PAGE="http://127.0.0.1:$PAGE_PORT"
"$BIN" --listen "127.0.0.1:$API_PORT" --cors-origin "$PAGE" --workers 2 >"$OUT/api-server.log" 2>&1 &
API_PID=$!
"$BIN" --listen "127.0.0.1:$PAGE_PORT" --workers 1 >"$OUT/page-server.log" 2>&1 &
PAGE_PID=$!
stop_servers() {
    for pid in "$API_PID" "$PAGE_PID"; do
        if kill -0 "$pid" 2>/dev/null; then
            kill -TERM "$pid"
            wait "$pid" || true
        fi
    done
}
trap stop_servers EXIT
for base in "$API" "$PAGE"; do
    ready=0
    for _ in $(seq 1 100); do
        if "$VENV/bin/python" -c "import urllib.request; urllib.request.urlopen('$base/readyz', timeout=1)" 2>/dev/null; then
            ready=1
            break
        fi
        sleep 0.1
    done
    [ "$ready" -eq 1 ] || { cat "$OUT"/*.log >&2; echo "$HERE: $base/readyz did not answer within 10 s" >&2; exit 1; }
done
set +e
BROWSER_API="$API" BROWSER_PAGE="$PAGE" BROWSER_OUT="$OUT" "$VENV/bin/python" "$HERE/test_dashboard.py"
rc=$?
set -e
stop_servers
trap - EXIT
if grep -l 'panicked' "$OUT"/*.log; then
    echo "$HERE: a server panicked (logs in $OUT/)" >&2
    rc=1
fi
exit "$rc"
