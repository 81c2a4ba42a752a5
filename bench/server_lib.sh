# Sourced by the server benchmarks (bench/load.sh, benches/server_throughput.sh): start and stop
# one bearing-server on 127.0.0.1:$PORT, and read wrk's report.
#   start_server [SERVER ARGS...]  starts "${SERVER_PREFIX[@]}" $SERVER_BIN with them, logging to
#                                  $SERVER_LOG, and waits (10 s at most) for /healthz; exits 1
#                                  when the port is taken or the server does not come up
#   stop_server                    SIGTERM and wait (also on EXIT, by the trap set here)
#   parse_wrk                      wrk --latency output on stdin -> "rps p50_us p99_us non200 n"
# Needs PORT; SERVER_BIN (target/release/bearing-server), SERVER_PREFIX (none; e.g.
# (taskset -c 1)) and SERVER_LOG (/tmp/bearing-bench-server.log) have defaults.
SERVER_BIN=${SERVER_BIN:-target/release/bearing-server}
SERVER_LOG=${SERVER_LOG:-/tmp/bearing-bench-server.log}
if [ -z "${SERVER_PREFIX+x}" ]; then SERVER_PREFIX=(); fi
server_pid=
start_server() {
    if python3 -c "import socket; socket.create_connection(('127.0.0.1', $PORT), 0.5)" 2>/dev/null; then
        echo "port $PORT is taken (PORT=... to choose another)" >&2; exit 1
    fi
    "${SERVER_PREFIX[@]}" "$SERVER_BIN" --listen "127.0.0.1:$PORT" --queue-depth 64 "$@" \
        >"$SERVER_LOG" 2>&1 &
    server_pid=$!
    for _ in $(seq 100); do
        if python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$PORT/healthz', timeout=1)" 2>/dev/null; then
            return
        fi
        sleep 0.1
    done
    echo "server did not start (log: $SERVER_LOG)" >&2; exit 1
}
stop_server() {
    if [ -n "$server_pid" ]; then
        kill -TERM "$server_pid" 2>/dev/null || true
        wait "$server_pid" || true
        server_pid=
    fi
}
trap stop_server EXIT
parse_wrk() {
    python3 -c '
import re, sys
t = sys.stdin.read()
def us(v):
    m = re.match(r"([\d.]+)(us|ms|s)", v)
    return float(m.group(1)) * {"us": 1, "ms": 1e3, "s": 1e6}[m.group(2)]
p = dict(re.findall(r"^\s+(50|99)%\s+(\S+)", t, re.M))
rps = float(re.search(r"Requests/sec:\s+([\d.]+)", t).group(1))
bad = re.search(r"Non-2xx or 3xx responses:\s+(\d+)", t)
n = int(re.search(r"(\d+) requests in", t).group(1))
print("%.0f %.0f %.0f %s %d" % (rps, us(p["50"]), us(p["99"]), bad.group(1) if bad else 0, n))
'
}
