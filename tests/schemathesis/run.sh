#!/usr/bin/env bash
# Schema-driven API tests: schemathesis (pinned in requirements.txt, a venv under target/)
# against a live bearing-server's /openapi.json with every check, the hooks of hooks.py (NDJSON
# for /v1/sweep, the cross-field rules) and schemathesis.toml. Builds nothing: tests/run.sh has
# built target/release/bearing-server. Fails on any schemathesis failure or a panic in the
# server's log.
#
# ST_MAX_EXAMPLES (default 100) bounds the generated cases per operation and phase;
# ST_SEED (default 1) makes a run repeatable.
set -euo pipefail
cd "$(dirname "$0")/../.."
HERE=tests/schemathesis
VENV=target/st-venv
BIN=target/release/bearing-server
OUT=target/schemathesis
[ -x "$BIN" ] || { echo "$HERE: $BIN is missing (tests/run.sh builds it)" >&2; exit 1; }
bash tests/venv.sh "$VENV" "$HERE/requirements.txt"
mkdir -p "$OUT"
PORT=$("$VENV/bin/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
BASE="http://127.0.0.1:$PORT"
# A short default deadline (2 s) so no case waits long; two workers, a queue of eight.
"$BIN" --listen "127.0.0.1:$PORT" --log-format json --default-timeout-ms 2000 --workers 2 --queue-depth 8 \
    >"$OUT/server.log" 2>&1 &
SERVER=$!
SERVER_RC=0
stop_server() {
    if kill -0 "$SERVER" 2>/dev/null; then
        kill -TERM "$SERVER"
        wait "$SERVER" || SERVER_RC=$?
    fi
}
trap stop_server EXIT
ready=0
for _ in $(seq 1 100); do
    if "$VENV/bin/python" -c "import urllib.request; urllib.request.urlopen('$BASE/readyz', timeout=1)" 2>/dev/null; then
        ready=1
        break
    fi
    kill -0 "$SERVER" 2>/dev/null || { cat "$OUT/server.log" >&2; echo "$HERE: the server exited" >&2; exit 1; }
    sleep 0.1
done
[ "$ready" -eq 1 ] || { echo "$HERE: $BASE/readyz did not answer within 10 s" >&2; exit 1; }
start=$(date +%s)
set +e
# Run from target/schemathesis, so whatever schemathesis keeps on disk stays under target/;
# no example database, so a run depends on its seed only.
ROOT=$(pwd)
(cd "$OUT" && SCHEMATHESIS_HOOKS=hooks PYTHONPATH="$ROOT/$HERE" "$ROOT/$VENV/bin/st" \
    --config-file "$ROOT/$HERE/schemathesis.toml" \
    run "$BASE/openapi.json" \
    --checks all \
    --max-examples "${ST_MAX_EXAMPLES:-100}" \
    --seed "${ST_SEED:-1}" \
    --workers 2 \
    --request-timeout 20 \
    --generation-database none \
    --report junit --report-dir . \
    --no-color)
rc=$?
set -e
echo "$HERE: schemathesis finished in $(( $(date +%s) - start )) s (exit $rc)"
stop_server
trap - EXIT
"$VENV/bin/python" "$HERE/log_summary.py" "$OUT/server.log"
if grep -n "panicked" "$OUT/server.log"; then
    echo "$HERE: the server log has a panic ($OUT/server.log)" >&2
    exit 1
fi
[ "$SERVER_RC" -eq 0 ] || { echo "$HERE: the server exited $SERVER_RC on SIGTERM" >&2; exit 1; }
[ "$rc" -eq 0 ] || { echo "$HERE: schemathesis failed (exit $rc); the server log is $OUT/server.log" >&2; exit "$rc"; }
