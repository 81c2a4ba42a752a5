#!/usr/bin/env python3
"""Soak and fault test of bearing-server (issue 7, item 3). Python 3 standard library only.

Loopback only, bounded in time (about the load duration + 1 min). Phases:
  1. A reference server (--no-cache) answers every well-formed request of the catalogue once,
     unloaded; those answers are the references. It is stopped with SIGTERM (exit 0 checked).
  2. The soak server: a small pool (--workers 2, --queue-depth 4), a small warm-start cache
     (1 MiB, 30 s idle) so that it evicts under the load, JSON logs to a file. RSS at start.
  3. Capacity: a closed loop of the mix with workers + queue_depth clients (so nothing is
     shed) for --warmup seconds; then a warm-up, the open loop below for --warmup seconds
     (RSS "warm" after it).
  4. Load: an open loop (Poisson arrivals) at --overload (2) x that capacity for --duration
     seconds: solves (a speed grid, healthy and defective, some with stability; a hot subset so
     the cache sees exact hits, the rest warm starts and misses), sweeps (read to the end, or
     dropped after a few lines), spectra, compare, simulate, resonance, fits, frequencies,
     requests with a tiny timeout_ms, unary requests abandoned by their client, bad requests
     (invalid fields, malformed JSON, a JSON array, wrong content type, oversized bodies,
     unknown routes, wrong methods).
  5. Checks: every well-formed request got its reference answer (to the tolerances below) or
     503 with Retry-After or 504; every tiny-timeout request 503/504 (a sweep may also stream
     its first points and end with a deadline_exceeded line); every bad request its 4xx with a
     JSON error naming the field; no other status; no connection error the client did not
     cause; after an idle pause /healthz and /readyz 200, the in-flight and queued gauges 0, the
     cache within its byte bound, RSS within the bound below; no "panicked" (nor ERROR line)
     in the log.
  6. SIGTERM during sweeps: two long sweeps mid-way, a third sweep and unary requests queued
     behind them, then SIGTERM: the sweeps' point lines are complete and equal to the
     reference prefix and each stream ends with an `unavailable` error line (or its summary);
     the queued sweep gets 503 `unavailable` (or a stream ending so); the unary requests get
     their answers; the process exits 0 within the grace period.

Tolerances. Newton stops at a residual of 1e-13 (the engine's default); a solve warm-started
from a cached neighbour and a cold one converge to the same orbit, differing by about
cond(J) x 1e-13, observed below 1e-10 (the script prints the largest difference seen). So
numbers are compared to |a - b| <= 1e-8 + 1e-9 |b| (coefficients are O(1) in units of delta0,
so 1e-8 is 100x the observed spread and far below any physical difference: neighbouring branches
near a fold differ by 0.1-1). Floquet multipliers come from the monodromy of that orbit, built
from the contact stiffness at the N samples; a contact's stiffness is 1.5 k delta^(1/2), so a
sample whose ball sits at the edge of contact moves the monodromy by ~sqrt(orbit difference),
not in proportion to it (Hoelder 1/2): at healthy 3040 rpm a warm and a cold solve 8e-14 apart
have multipliers 1.1-1.6e-7 apart, 0.3-0.5 sqrt(difference), and one CI run met 1.2e-6. So the
multipliers are compared as a set to 5e-5 = 0.5 sqrt(1e-8), the multiplier spread the
coefficients' own tolerance admits (branches that differ physically differ by > 1e-3), and
`stable` must agree unless the largest modulus is within that of 1.
Iteration counts, residual, route and warm_start describe how a solve was reached, not the
answer, and are not compared for solves. Sweeps, spectra, fits, compare, simulate and
resonance do not use the cache (deterministic), compared with the same tolerance.
The solve grid avoids the hysteresis intervals of both models (healthy: folds 1770-1787,
3480-3667, 4426-4630 rpm; defective: folds between 1018 and 2145, 3502-3626, 4074-4310 rpm,
from a 25 rpm up/down sweep), where a warm start may rightly follow the other branch.

RSS bound. The only state that outlives a request is the warm-start cache, bounded by
--cache-max-bytes (estimated bytes: moka's and the index's overhead are not counted, so allow
3x). Allocator retention (glibc per-thread arenas) is bounded by the peak concurrent working
set (connections and request bodies in flight, which the pool does not bound: a body is read
before admission), which the warm-up, the same open loop, already reached; allow 25 % of the
warm RSS for its fragmentation. Bound: after <= warm * 1.25 + 3 * cache_max_bytes.
A leak of even 1 KiB per request would exceed it (the load sends ~10^5 requests).
"""

import argparse
import copy
import csv
import http.client
import json
import math
import os
import queue
import random
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import Counter, defaultdict

HOST = "127.0.0.1"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
JSON_CT = {"Content-Type": "application/json"}
TOL_ABS, TOL_REL = 1e-8, 1e-9
TOL_MULT = 0.5 * math.sqrt(TOL_ABS)  # 5e-5: the multipliers are Hoelder-1/2 in the orbit (above)
GRACE_S = 30.0  # SIGTERM to exit (the Kubernetes manifest allows 90 s)

# ---------------------------------------------------------------------------------------------
# The server process


def free_port():
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, binary, log_path, args):
        self.port = free_port()
        self.log_path = log_path
        self.log = open(log_path, "wb")
        env = dict(os.environ, RUST_LOG=os.environ.get("RUST_LOG", "info"))
        cmd = [binary, "--listen", f"{HOST}:{self.port}", "--log-format", "json", *args]
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, env=env)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise SystemExit(f"server exited at start ({self.proc.returncode}); see {log_path}")
            try:
                if get(self.port, "/readyz")[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.05)
        raise SystemExit("server did not become ready in 20 s")

    def rss_kib(self):
        with open(f"/proc/{self.proc.pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        return -1

    def terminate(self, grace=GRACE_S):
        """SIGTERM; returns (exit code or None if it had to be killed, seconds to exit)."""
        t0 = time.monotonic()
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            rc = None
        self.log.close()
        return rc, time.monotonic() - t0


def get(port, path, timeout=10):
    c = http.client.HTTPConnection(HOST, port, timeout=timeout)
    try:
        c.request("GET", path)
        r = c.getresponse()
        return r.status, r.read()
    finally:
        c.close()


def metrics(port):
    st, body = get(port, "/metrics")
    out = {}
    for line in body.decode().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, _, val = line.rpartition(" ")
        try:
            out[name] = float(val)
        except ValueError:
            pass
    return out


# ---------------------------------------------------------------------------------------------
# The catalogue of requests


class Req:
    """One request: well-formed (ref_key names its reference) or bad (expect = status, code,
    field). `stream` (sweep NDJSON), `drop_after` (read that many lines, then close),
    `tiny` (must not complete), `abandon` (close right after sending)."""

    def __init__(self, kind, method, path, body=None, headers=None, ref_key=None,
                 expect=None, stream=False, drop_after=0, tiny=False, abandon=False):
        self.kind, self.method, self.path = kind, method, path
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
        self.body = body
        self.headers = JSON_CT if headers is None else headers
        self.ref_key, self.expect, self.stream = ref_key, expect, stream
        self.drop_after, self.tiny, self.abandon = drop_after, tiny, abandon


DEFECT = {"defect": {}}


def grid():
    """(model name, rpm) of the solve grid, away from the hysteresis intervals."""
    g = []
    for lo, hi in [(2400, 3300), (4800, 5800)]:
        g += [("healthy", float(r)) for r in range(lo, hi + 1, 2)]
    for lo, hi in [(2300, 3300), (4700, 5800)]:
        g += [("defective", float(r)) for r in range(lo, hi + 1, 2)]
    return g


def solve_body(model, rpm, stability=False, **extra):
    b = {"speed_rpm": rpm, "timeout_ms": 20000, **extra}
    if model == "defective":
        b["model"] = DEFECT
    if stability:
        b["stability"] = True
    return b


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


SWEEPS = {
    "s_h_2300": {"from_rpm": 2300, "to_rpm": 2400, "step_rpm": 50},
    "s_h_fold": {"from_rpm": 1700, "to_rpm": 1850, "step_rpm": 25, "direction": "up_down"},
    "s_d_2000": {"from_rpm": 2000, "to_rpm": 2600, "step_rpm": 50, "model": DEFECT},
    "s_d_4000": {"from_rpm": 4000, "to_rpm": 4200, "step_rpm": 25, "model": DEFECT},
}
LONG_SWEEP = {"from_rpm": 2000, "to_rpm": 5000, "step_rpm": 25}
TERM_SWEEPS = {
    # The defective ones take ~20 ms a point (1002 and 501 points): mid-way at SIGTERM. The
    # healthy one (~0.2 ms a point) is queued behind them then.
    "t_h": {"from_rpm": 1000, "to_rpm": 6000, "step_rpm": 2, "direction": "up_down"},
    "t_d": {"from_rpm": 1000, "to_rpm": 6000, "step_rpm": 10, "direction": "up_down",
            "model": DEFECT},
    "t_d_down": {"from_rpm": 1000, "to_rpm": 6000, "step_rpm": 10, "direction": "down",
                 "model": DEFECT},
}


class Catalogue:
    def __init__(self):
        lt = read_csv(os.path.join(ROOT, "tests/data/load_test.csv"))
        fd = read_csv(os.path.join(ROOT, "tests/data/free_decay.csv"))
        meas = [{"load_n": float(r["load_n"]), "displacement_m": float(r["displacement_m"])}
                for r in lt]
        t = [float(r["time_s"]) for r in fd]
        x = [float(r["displacement_m"]) for r in fd]
        self.grid = grid()
        self.stab = [p for i, p in enumerate(self.grid) if i % 10 == 0]
        rng = random.Random(7)
        self.hot = rng.sample(self.grid, 40)
        # Well-formed, unary (key -> Req) beside the solves.
        u = {}
        u["spectrum_d4055"] = Req("spectrum", "POST", "/v1/spectrum",
                                  {"speed_rpm": 4055, "model": DEFECT})
        u["spectrum_h3000"] = Req("spectrum", "POST", "/v1/spectrum",
                                  {"speed_rpm": 3000, "window": "flat_top"})
        n = 4096
        u["spectrum_signal"] = Req("spectrum", "POST", "/v1/spectrum", {
            "speed_rpm": 4055, "signal": {"sample_rate_hz": 16384.0, "x": x[:n], "y": x[n:2 * n]}})
        u["compare_4055"] = Req("compare", "POST", "/v1/compare", {"speed_rpm": 4055})
        u["simulate_4055"] = Req("simulate", "POST", "/v1/simulate",
                                 {"speed_rpm": 4055, "duration_s": 0.05, "model": DEFECT})
        u["resonance_small"] = Req("resonance", "POST", "/v1/resonance",
                                   {"from_rpm": 2000, "to_rpm": 2600, "step_rpm": 50})
        u["fit_k"] = Req("fit_stiffness", "POST", "/v1/stiffness/fit", {"measurements": meas})
        u["fit_k_clear"] = Req("fit_stiffness", "POST", "/v1/stiffness/fit",
                               {"measurements": meas, "fit_clearance": True})
        u["fit_c"] = Req("fit_damping", "POST", "/v1/damping/fit",
                         {"time_s": t, "displacement_m": x})
        u["freq_get"] = Req("frequencies", "GET", "/v1/frequencies?speed_rpm=4055", headers={})
        u["freq_post"] = Req("frequencies", "POST", "/v1/frequencies",
                             {"speed_rpm": 3000, "model": DEFECT})
        self.tiny_sim = {f"tiny_sim_{r}": {"speed_rpm": float(r), "duration_s": 1.0,
                                           "sample_rate_hz": 1000.0, "start": "rest"}
                         for r in (2100, 2700, 3300, 3900, 4500)}
        for k, b in self.tiny_sim.items():
            u[k] = Req("simulate", "POST", "/v1/simulate", b)
        for k, r in u.items():
            r.ref_key = k
        self.unary = u
        self.sweeps = {k: Req("sweep", "POST", "/v1/sweep", {**b, "timeout_ms": 30000},
                              ref_key=k, stream=True) for k, b in SWEEPS.items()}
        self.sweeps["long"] = Req("sweep", "POST", "/v1/sweep", LONG_SWEEP, ref_key="long",
                                  stream=True)
        for k, b in TERM_SWEEPS.items():
            self.sweeps[k] = Req("sweep", "POST", "/v1/sweep", b, ref_key=k, stream=True)
        # In flight at SIGTERM: a family the load never asks for (no cache hit), an RK solve.
        self.term_unary = {
            "term_h12": Req("solve", "POST", "/v1/solve",
                            solve_body("healthy", 2500.0, harmonics=12), ref_key="term_h12"),
            "term_rk": Req("solve", "POST", "/v1/solve",
                           {"speed_rpm": 3000.0, "method": "rk"}, ref_key="term_rk"),
            "term_fit_c": Req("fit_damping", "POST", "/v1/damping/fit",
                              {"time_s": t, "displacement_m": x}, ref_key="term_fit_c"),
        }
        self.bad = self._bad(meas)

    def solve_req(self, model, rpm, stability):
        key = ("solve", model, rpm, stability)
        return Req("solve_stab" if stability else "solve", "POST", "/v1/solve",
                   solve_body(model, rpm, stability), ref_key=key)

    def references_to_compute(self):
        out = []
        for m, r in self.grid:
            out.append(self.solve_req(m, r, False))
        for m, r in self.stab:
            out.append(self.solve_req(m, r, True))
        out += list(self.unary.values()) + list(self.sweeps.values())
        out += list(self.term_unary.values())
        return out

    @staticmethod
    def _bad(meas):
        S, F = "/v1/solve", "invalid_argument"
        big = b'{"speed_rpm": 3000, "model": {"bearing": {"balls": 9}}, "pad": "' + \
            b"x" * (5 << 20) + b'"}'
        rows = [
            # (name, method, path, body, headers, status, code, field)
            ("neg_speed", "POST", S, {"speed_rpm": -100}, None, 400, F, "speed_rpm"),
            ("no_speed", "POST", S, {}, None, 400, F, "speed_rpm"),
            ("balls", "POST", S, {"speed_rpm": 3000, "model": {"bearing": {"balls": 2}}}, None,
             400, F, "model.bearing.balls"),
            ("depth", "POST", S, {"speed_rpm": 3000, "model": {"defect": {"depth_m": -1}}},
             None, 400, F, "model.defect.depth_m"),
            ("type", "POST", S, {"speed_rpm": "fast"}, None, 400, F, "speed_rpm"),
            ("unknown_field", "POST", S, {"speed_rpm": 3000, "speed": 1}, None, 400, F, "speed"),
            ("method", "POST", S, {"speed_rpm": 3000, "method": "euler"}, None, 400, F, "method"),
            ("harmonics", "POST", S, {"speed_rpm": 3000, "harmonics": 0}, None, 400, F,
             "harmonics"),
            ("timeout0", "POST", S, {"speed_rpm": 3000, "timeout_ms": 0}, None, 400, F,
             "timeout_ms"),
            ("guess", "POST", S, {"speed_rpm": 3000, "initial_guess": {
                "x": {"mean": 0, "cos": [1], "sin": []}, "y": {"mean": 0, "cos": [1], "sin": [1]}}},
             None, 400, F, "initial_guess.x"),
            ("huge_number", "POST", S, b'{"speed_rpm": 1e999}', None, 400, F, "speed_rpm"),
            ("truncated", "POST", S, b'{"speed_rpm": 30', None, 400, F, None),
            ("trailing", "POST", S, b'{"speed_rpm": 3000} x', None, 400, F, None),
            ("array", "POST", S, b'[null,3000,null,null,null,null,null,null,null,null]', None,
             400, F, None),
            ("not_utf8", "POST", S, b'{"speed_rpm": 3000, "method": "\xff\xfe"}', None, 400, F,
             None),
            ("empty", "POST", S, b"", None, 400, F, None),
            ("text_plain", "POST", S, {"speed_rpm": 3000}, {"Content-Type": "text/plain"}, 415,
             "unsupported_media_type", None),
            ("no_ct", "POST", S, {"speed_rpm": 3000}, {}, 415, "unsupported_media_type", None),
            ("oversized", "POST", S, big, None, 413, "payload_too_large", None),
            ("sweep_step0", "POST", "/v1/sweep", {"from_rpm": 2000, "to_rpm": 3000,
                                                  "step_rpm": 0}, None, 400, F, "step_rpm"),
            ("sweep_dir", "POST", "/v1/sweep", {"from_rpm": 2000, "to_rpm": 3000,
                                                "step_rpm": 10, "direction": "sideways"},
             None, 400, F, "direction"),
            ("sweep_points", "POST", "/v1/sweep", {"from_rpm": 100, "to_rpm": 20000,
                                                   "step_rpm": 0.01}, None, 400, F, "step_rpm"),
            ("fit_one", "POST", "/v1/stiffness/fit", {"measurements": meas[:1]}, None, 400, F,
             "measurements"),
            ("fit_negative", "POST", "/v1/stiffness/fit", {"measurements": [
                meas[0], {"load_n": -1, "displacement_m": 2e-5}, meas[2]]}, None, 400, F,
             "measurements[1].load_n"),
            ("decay_lengths", "POST", "/v1/damping/fit", {"time_s": [0, 1, 2],
                                                          "displacement_m": [1, 2]},
             None, 400, F, "displacement_m"),
            ("sim_duration", "POST", "/v1/simulate", {"speed_rpm": 3000, "duration_s": 100},
             None, 400, F, "duration_s"),
            ("window", "POST", "/v1/spectrum", {"speed_rpm": 3000, "window": "hamming"}, None,
             400, F, "window"),
            ("freq_nan", "GET", "/v1/frequencies?speed_rpm=abc", None, {}, 400, F, "speed_rpm"),
            ("freq_param", "GET", "/v1/frequencies?rpm=3", None, {}, 400, F, "rpm"),
            ("route_post", "POST", "/v1/nope", {}, None, 404, "not_found", None),
            ("route_get", "GET", "/nope/deeper?x=1", None, {}, 404, "not_found", None),
            ("get_solve", "GET", S, None, {}, 405, "method_not_allowed", None),
            ("delete_sweep", "DELETE", "/v1/sweep", None, {}, 405, "method_not_allowed", None),
        ]
        out = {}
        for name, method, path, body, headers, status, code, field in rows:
            out[name] = Req("bad:" + name, method, path, body, headers,
                            expect=(status, code, field))
        return out

    def pick(self, rng):
        """One request of the mix (weights per arrival)."""
        x = rng.random()
        if x < 0.40:
            if rng.random() < 0.3:
                m, r = rng.choice(self.hot)
                return self.solve_req(m, r, False)
            if rng.random() < 0.1:
                m, r = rng.choice(self.stab)
                return self.solve_req(m, r, True)
            m, r = rng.choice(self.grid)
            return self.solve_req(m, r, False)
        x -= 0.40
        if x < 0.08:
            return self.sweeps[rng.choice(list(SWEEPS))]
        x -= 0.08
        if x < 0.04:
            s = self.sweeps["long"]
            return Req("sweep_drop", "POST", s.path, s.body, ref_key="long", stream=True,
                       drop_after=rng.randint(1, 6))
        x -= 0.04
        if x < 0.16:
            k = rng.choice(["spectrum_d4055", "spectrum_h3000", "spectrum_signal", "compare_4055",
                            "simulate_4055", "resonance_small", "fit_k", "fit_k_clear", "fit_c",
                            "fit_c", "freq_get", "freq_post"])
            return self.unary[k]
        x -= 0.16
        if x < 0.05:
            y = rng.random()
            if y < 0.4:
                return Req("tiny_timeout", "POST", "/v1/resonance", {"timeout_ms": 2}, tiny=True)
            if y < 0.8:
                return Req("tiny_timeout", "POST", "/v1/sweep",
                           {**TERM_SWEEPS["t_h"], "timeout_ms": 3}, stream=True, tiny=True,
                           ref_key="t_h")
            # A 1 s RK time series from rest (~30 ms of CPU, never cached; not an RK solve: one
            # that finished after its client's 504 is cached, and a later one near its speed
            # warm-starts from it and may answer within 1 ms). The solve does not watch its
            # flag, so when it started before its deadline it runs to the end, and the answer
            # can still be returned when the runtime's timer fires late (the runtime thread
            # busy): then it must be the reference's.
            k = rng.choice(list(self.tiny_sim))
            return Req("tiny_timeout", "POST", "/v1/simulate",
                       {**self.tiny_sim[k], "timeout_ms": 1}, tiny=True, ref_key=k)
        x -= 0.05
        if x < 0.01:
            return Req("abandon", "POST", "/v1/resonance", {}, abandon=True)
        bad = list(self.bad.values())
        r = rng.choice(bad)
        if r.kind == "bad:oversized" and rng.random() < 0.8:
            r = self.bad["truncated"]  # 5 MiB bodies: keep them rare
        return r


# ---------------------------------------------------------------------------------------------
# Doing one request


class Result:
    __slots__ = ("req", "status", "headers", "body", "lines", "error", "client_closed",
                 "latency", "partial")

    def __init__(self, req):
        self.req, self.status, self.headers, self.body = req, None, {}, b""
        self.lines, self.error, self.client_closed, self.latency = [], None, False, 0.0
        self.partial = False  # the last line had no newline


class Client:
    """One keep-alive connection per thread."""

    early_answers = 0  # answers read after the server stopped reading the body (all clients)

    def __init__(self, port):
        self.port, self.conn = port, None

    def close(self):
        if self.conn is not None:
            self.conn.close()
            self.conn = None

    def do(self, req):
        res = Result(req)
        t0 = time.monotonic()
        if self.conn is None:
            self.conn = http.client.HTTPConnection(HOST, self.port, timeout=120)
        c = self.conn
        try:
            hdr = dict(req.headers)
            if req.body is not None:
                hdr["Content-Length"] = str(len(req.body))
            try:
                c.request(req.method, req.path, req.body, hdr)
            except (BrokenPipeError, ConnectionResetError):
                # The server may answer (413) and close before the whole body is sent; a
                # careful client still reads that answer (below); if there is none, it is an
                # error like any other.
                res.partial = True
            if req.abandon:
                time.sleep(0.02)
                res.client_closed = True
                self.close()
                return res
            r = c.getresponse()
            if res.partial:
                res.partial = False
                Client.early_answers += 1
            res.status = r.status
            res.headers = {k.lower(): v for k, v in r.getheaders()}
            if req.stream and r.status == 200:
                while True:
                    line = r.readline()
                    if not line:
                        break
                    if not line.endswith(b"\n"):
                        res.partial = True
                    res.lines.append(line)
                    if req.drop_after and len(res.lines) >= req.drop_after:
                        res.client_closed = True
                        self.close()
                        break
            else:
                res.body = r.read()
            if r.will_close:
                self.close()
        except (OSError, http.client.HTTPException) as e:
            res.error = f"{type(e).__name__}: {e}"
            self.close()
        res.latency = time.monotonic() - t0
        return res


# ---------------------------------------------------------------------------------------------
# Comparing answers


def num_close(a, b, tol=TOL_ABS):
    return abs(a - b) <= tol + TOL_REL * abs(b)


class Diffs:
    """The largest numeric difference seen in accepted comparisons (for the report)."""

    def __init__(self):
        self.max_abs = 0.0
        self.lock = threading.Lock()

    def note(self, d):
        if d > self.max_abs:
            with self.lock:
                self.max_abs = max(self.max_abs, d)


DIFFS = Diffs()
SOLVE_IGNORE = {"iterations", "total_iterations", "residual_norm", "route", "warm_start"}


def multipliers_match(a, b):
    if len(a) != len(b):
        return f"{len(a)} multipliers, reference {len(b)}"
    left = list(a)
    for m in b:
        best = min(range(len(left)), key=lambda i: math.hypot(left[i][0] - m[0], left[i][1] - m[1]))
        d = math.hypot(left[best][0] - m[0], left[best][1] - m[1])
        if d > TOL_MULT:
            return f"multiplier {m} unmatched (nearest {left[best]}, {d:.2e})"
        left.pop(best)
    return None


def diff(a, b, path="", ignore=frozenset()):
    """None when `a` (got) equals `b` (reference) to the tolerances; else where and how not."""
    if isinstance(b, dict):
        if not isinstance(a, dict):
            return f"{path}: {type(a).__name__}, reference object"
        if set(a) - ignore != set(b) - ignore:
            return f"{path}: keys {sorted(set(a) ^ set(b))} differ"
        if "multipliers" in b and path.endswith("stability"):
            m = multipliers_match(a["multipliers"], b["multipliers"])
            if m:
                return f"{path}.multipliers: {m}"
            if abs(b["max_floquet_multiplier"] - a["max_floquet_multiplier"]) > TOL_MULT:
                return f"{path}.max_floquet_multiplier: {a['max_floquet_multiplier']} vs {b['max_floquet_multiplier']}"
            if a["stable"] != b["stable"] and abs(b["max_floquet_multiplier"] - 1) > TOL_MULT:
                return f"{path}.stable: {a['stable']} vs {b['stable']}"
            return None
        for k in b:
            if k in ignore:
                continue
            d = diff(a[k], b[k], f"{path}.{k}", ignore)
            if d:
                return d
        return None
    if isinstance(b, list):
        if not isinstance(a, list) or len(a) != len(b):
            return f"{path}: length {len(a) if isinstance(a, list) else a!r} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = diff(x, y, f"{path}[{i}]", ignore)
            if d:
                return d
        return None
    if isinstance(b, bool) or isinstance(a, bool) or b is None or isinstance(b, str):
        return None if a == b else f"{path}: {a!r} vs {b!r}"
    if isinstance(b, (int, float)):
        if not isinstance(a, (int, float)):
            return f"{path}: {a!r} vs {b!r}"
        if isinstance(b, int) and isinstance(a, int) and not path.endswith("speed_rpm"):
            return None if a == b else f"{path}: {a} vs {b}"
        if not num_close(a, b):
            return f"{path}: {a!r} vs {b!r} (|diff| {abs(a - b):.2e})"
        DIFFS.note(abs(a - b))
        return None
    return None if a == b else f"{path}: {a!r} vs {b!r}"


def parse_lines(lines):
    """NDJSON lines -> objects; raises ValueError on a line that is not complete JSON."""
    out = []
    for i, l in enumerate(lines):
        if not l.endswith(b"\n"):
            raise ValueError(f"line {i} has no newline")
        out.append(json.loads(l))
    return out


def check_stream_prefix(got, ref, where):
    """`got` point lines must be the first points of the reference stream."""
    ref_points = [x for x in ref if "summary" not in x and "error" not in x]
    if len(got) > len(ref_points):
        return f"{where}: {len(got)} points, reference has {len(ref_points)}"
    for i, p in enumerate(got):
        d = diff(p, ref_points[i], f"point[{i}]")
        if d:
            return f"{where}: {d}"
    return None


# ---------------------------------------------------------------------------------------------
# Judging one result


class Judge:
    def __init__(self, refs):
        self.refs = refs
        self.violations = []
        self.lock = threading.Lock()
        self.by_kind = defaultdict(Counter)
        self.latency = defaultdict(list)
        self.sent = Counter()
        self.late_answers = 0  # tiny-timeout requests answered (correctly) all the same

    def violation(self, res, msg):
        with self.lock:
            if len(self.violations) < 10000:
                r = res.req
                self.violations.append(f"{r.kind} {r.method} {r.path}: {msg}")

    def record(self, res):
        r = res.req
        outcome = ("client_closed" if res.client_closed and res.status is None
                   else "conn_error" if res.error else str(res.status))
        if r.stream and res.status == 200 and res.lines:
            last = res.lines[-1]
            if res.client_closed:
                outcome = "200 dropped"
            elif b'"error"' in last:
                try:
                    outcome = "200+" + json.loads(last)["error"]["code"]
                except ValueError:
                    pass
        with self.lock:
            self.sent[r.kind] += 1
            self.by_kind[r.kind][outcome] += 1
            self.latency[r.kind].append(res.latency)
        try:
            self.judge(res)
        except Exception as e:  # a check that cannot even parse the answer is a violation
            self.violation(res, f"unexpected answer ({type(e).__name__}: {e}): "
                                f"{res.status} {res.body[:200]!r}")

    def error_body(self, res):
        b = json.loads(res.body)
        return b["error"]

    def shed_or_timeout(self, res, allow_unavailable=False):
        """503 with Retry-After / 504 with a JSON error; True when it is one."""
        if res.status == 503:
            e = self.error_body(res)
            if e["code"] == "unavailable" and allow_unavailable:
                return True
            if e["code"] != "resource_exhausted":
                self.violation(res, f"503 with code {e['code']}")
            elif "retry-after" not in res.headers:
                self.violation(res, "503 without Retry-After")
            return True
        if res.status == 504:
            e = self.error_body(res)
            if e["code"] != "deadline_exceeded":
                self.violation(res, f"504 with code {e['code']}")
            return True
        return False

    def judge(self, res, allow_unavailable=False):
        r = res.req
        if res.client_closed and r.abandon:
            return
        if res.error:
            self.violation(res, f"connection error the client did not cause: {res.error}")
            return
        if res.req.expect:
            status, code, field = r.expect
            if res.status != status:
                self.violation(res, f"status {res.status}, expected {status}: {res.body[:200]!r}")
                return
            e = self.error_body(res)
            if e.get("code") != code:
                self.violation(res, f"code {e.get('code')}, expected {code}")
            if field is not None and e.get("field") != field:
                self.violation(res, f"field {e.get('field')!r}, expected {field!r}")
            if not e.get("message"):
                self.violation(res, "no message")
            return
        if self.shed_or_timeout(res, allow_unavailable):
            return
        if res.status != 200:
            self.violation(res, f"status {res.status}: {res.body[:300]!r}")
            return
        ref = self.refs.get(r.ref_key) if r.ref_key is not None else None
        if r.stream:
            self.judge_stream(res, ref, allow_unavailable)
            return
        if r.tiny:
            if ref is None:
                self.violation(res, f"tiny timeout_ms but 200 in {res.latency * 1e3:.1f} ms")
                return
            with self.lock:
                self.late_answers += 1
        got = json.loads(res.body)
        ignore = SOLVE_IGNORE if r.kind.startswith("solve") else frozenset()
        d = diff(got, ref, "", ignore)
        if d:
            self.violation(res, f"answer differs from the reference: {d}")

    def judge_stream(self, res, ref, allow_unavailable):
        r = res.req
        lines = res.lines
        if res.client_closed:
            # Dropped by the client after drop_after lines: those must be complete and right.
            try:
                got = parse_lines(lines)
            except ValueError as e:
                self.violation(res, f"bad NDJSON line before the client left: {e}")
                return
            d = check_stream_prefix(got, ref, "dropped stream")
            if d:
                self.violation(res, d)
            return
        if res.partial:
            self.violation(res, "the stream ended inside a line (no newline)")
            return
        try:
            got = parse_lines(lines)
        except ValueError as e:
            self.violation(res, f"bad NDJSON line: {e}")
            return
        if not got:
            self.violation(res, "empty 200 stream")
            return
        last, points = got[-1], got[:-1]
        if "summary" in last:
            if r.tiny:
                self.violation(res, "tiny timeout_ms but the sweep completed")
            d = diff(got, ref, "stream")
            if d:
                self.violation(res, f"stream differs from the reference: {d}")
            return
        if "error" in last:
            code = last["error"].get("code")
            ok = {"deadline_exceeded"} | ({"unavailable"} if allow_unavailable else set())
            if code not in ok:
                self.violation(res, f"stream ended with error {code}: {last}")
            d = check_stream_prefix(points, ref, "stream before its error")
            if d:
                self.violation(res, d)
            return
        self.violation(res, f"stream ended without summary or error line: {lines[-1][:200]!r}")


# ---------------------------------------------------------------------------------------------
# Loads


def run_closed(port, pick, threads, duration, judge, stop_on=None):
    """Each of `threads` clients sends the next request when the last is answered."""
    end = time.monotonic() + duration
    done = Counter()
    lock = threading.Lock()

    def loop(seed):
        rng, cl = random.Random(seed), Client(port)
        while time.monotonic() < end:
            res = cl.do(pick(rng))
            judge.record(res)
            with lock:
                done["n"] += 1
        cl.close()

    ts = [threading.Thread(target=loop, args=(1000 + i,)) for i in range(threads)]
    t0 = time.monotonic()
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return done["n"] / (time.monotonic() - t0)


def run_open(port, pick, rate, duration, threads, judge, on_tick=None):
    """Poisson arrivals at `rate`/s handed to `threads` clients; returns (sent, lag p99)."""
    q = queue.Queue()
    lags = []
    lag_lock = threading.Lock()

    def worker():
        cl = Client(port)
        while True:
            item = q.get()
            if item is None:
                break
            due, req = item
            lag = time.monotonic() - due
            with lag_lock:
                lags.append(lag)
            judge.record(cl.do(req))
        cl.close()

    ts = [threading.Thread(target=worker, daemon=True) for _ in range(threads)]
    for t in ts:
        t.start()
    rng = random.Random(42)
    t0 = time.monotonic()
    due, sent, next_tick = t0, 0, t0
    while True:
        due += rng.expovariate(rate)
        if due - t0 >= duration:
            break
        now = time.monotonic()
        if due > now:
            time.sleep(due - now)
        q.put((due, pick(rng)))
        sent += 1
        if on_tick and time.monotonic() >= next_tick:
            on_tick(time.monotonic() - t0)
            next_tick += 2.0
    for _ in ts:
        q.put(None)
    for t in ts:
        t.join(timeout=180)
    lags.sort()
    return sent, time.monotonic() - t0, (lags[int(0.99 * (len(lags) - 1))] if lags else 0.0)


# ---------------------------------------------------------------------------------------------
# References


# The reference run's deadline [ms]: an answer does not depend on its request's deadline, but
# on a loaded machine a short solve queued behind the catalogue's sweeps on the reference
# server's 2 workers can wait past the 20 s the soak itself gives it (seen once in CI at load
# ~5: term_h12, a 2500 rpm solve, 504 after 20 s in the queue). The references are then
# computed with this one, far above the catalogue's longest request.
REFERENCE_TIMEOUT_MS = 600_000


def reference_copy(r):
    """`r` with its body's `timeout_ms` raised to REFERENCE_TIMEOUT_MS (the same request else)."""
    try:
        body = json.loads(r.body) if r.body else None
    except ValueError:
        return r
    if not isinstance(body, dict) or "timeout_ms" not in body:
        return r
    body["timeout_ms"] = REFERENCE_TIMEOUT_MS
    c = copy.copy(r)
    c.body = json.dumps(body).encode()
    return c


def compute_references(binary, cat, logdir):
    srv = Server(binary, os.path.join(logdir, "reference-server.log"),
                 ["--no-cache", "--workers", "2", "--queue-depth", "64"])
    refs, errors = {}, []
    todo = queue.Queue()
    reqs = cat.references_to_compute()
    for r in reqs:
        todo.put(reference_copy(r))

    def worker():
        cl = Client(srv.port)
        while True:
            try:
                r = todo.get_nowait()
            except queue.Empty:
                break
            res = cl.do(r)
            if res.error or res.status != 200:
                errors.append(f"reference {r.ref_key}: {res.status} {res.error} {res.body[:200]!r}")
                continue
            if r.stream:
                got = parse_lines(res.lines)
                if "summary" not in got[-1]:
                    errors.append(f"reference {r.ref_key}: stream ended with {got[-1]}")
                refs[r.ref_key] = got
            else:
                refs[r.ref_key] = json.loads(res.body)
        cl.close()

    t0 = time.monotonic()
    ts = [threading.Thread(target=worker) for _ in range(3)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    took = time.monotonic() - t0
    rc, _ = srv.terminate()
    if rc != 0:
        errors.append(f"reference server exited {rc} on SIGTERM")
    # Solves that did not converge are no reference to compare warm starts with.
    for k, v in refs.items():
        if isinstance(k, tuple) and not v.get("converged"):
            errors.append(f"reference solve {k} did not converge")
    return refs, errors, took, len(reqs)


# ---------------------------------------------------------------------------------------------
# SIGTERM phase


def sigterm_phase(srv, cat, judge):
    out = {}
    lock = threading.Lock()
    progress = defaultdict(int)

    def stream(name, req):
        cl = Client(srv.port)
        res = Result(req)
        t0 = time.monotonic()
        try:
            cl.conn = http.client.HTTPConnection(HOST, srv.port, timeout=120)
            cl.conn.request("POST", req.path, req.body, {**JSON_CT,
                                                         "Content-Length": str(len(req.body))})
            r = cl.conn.getresponse()
            res.status = r.status
            res.headers = {k.lower(): v for k, v in r.getheaders()}
            if r.status == 200:
                while True:
                    line = r.readline()
                    if not line:
                        break
                    if not line.endswith(b"\n"):
                        res.partial = True
                    res.lines.append(line)
                    with lock:
                        progress[name] += 1
            else:
                res.body = r.read()
        except (OSError, http.client.HTTPException) as e:
            res.error = f"{type(e).__name__}: {e}"
        res.latency = time.monotonic() - t0
        cl.close()
        with lock:
            out[name] = res

    def unary(name, req):
        res = Client(srv.port).do(req)
        with lock:
            out[name] = res

    ts = []
    for name in ["t_d", "t_d_down"]:
        t = threading.Thread(target=stream, args=(name, cat.sweeps[name]))
        t.start()
        ts.append(t)
    # Mid-way: both have streamed some points (and have hundreds to go).
    end = time.monotonic() + 20
    while time.monotonic() < end and min(progress["t_d"], progress["t_d_down"]) < 15:
        time.sleep(0.01)
    queued = [("t_h_queued", stream, cat.sweeps["t_h"])] + \
        [(k, unary, r) for k, r in cat.term_unary.items()]
    for name, fn, req in queued:
        t = threading.Thread(target=fn, args=(name, req))
        t.start()
        ts.append(t)
        time.sleep(0.02)
    time.sleep(0.2)
    m = metrics(srv.port)
    # The points read when the signal goes: taken after the metrics call, right before it (the
    # call took long enough for a fast sweep to stream a few more points in between).
    at_term = dict(progress)
    rc, took = srv.terminate()
    for t in ts:
        t.join(timeout=GRACE_S + 10)
    report = {"exit_code": rc, "exit_s": took, "points_at_sigterm": at_term,
              "gauges_at_sigterm": (m.get("bearing_solves_in_flight"),
                                    m.get("bearing_solves_queued"))}
    viol = []
    if rc != 0:
        viol.append(f"SIGTERM: exit code {rc} (None: still running after {GRACE_S} s, killed)")
    for name, res in sorted(out.items()):
        before = len(judge.violations)
        judge.judge(res, allow_unavailable=True)
        msgs = judge.violations[before:]
        del judge.violations[before:]
        viol += [f"SIGTERM {name}: {v}" for v in msgs]
        desc = f"{res.status}"
        if res.req.stream and res.lines:
            try:
                last = json.loads(res.lines[-1])
                desc += f", {len(res.lines) - 1} points then " + (
                    f"error {last['error']['code']}" if "error" in last else
                    "summary" if "summary" in last else "a point (no status line)")
            except ValueError:
                desc += ", last line not JSON"
        elif res.body:
            try:
                b = json.loads(res.body)
                desc += f" {b['error']['code']}" if "error" in b else " answer"
            except ValueError:
                pass
        if res.error:
            desc += f" {res.error}"
        report[name] = desc
        if name in ("t_d", "t_d_down"):
            last = res.lines[-1] if res.lines else b""
            if res.status == 200 and b'"summary"' not in last and b'"unavailable"' not in last:
                viol.append(f"SIGTERM {name}: the stream did not end with `unavailable` or its summary")
            # It stops after the point in progress: what arrives after the signal is at most
            # the points already buffered (4, ops::SWEEP_BUFFER), the one being solved, and the
            # lines already written to the socket that the reader thread had not yet counted
            # (the defective sweep's points above 2000 rpm take ~2 ms: a reader a few ms behind
            # holds 2–3; measured 8 in all once). 10 still tells a sweep that stops from one
            # that does not (hundreds of points left at the signal).
            after = len(res.lines) - 1 - at_term.get(name, 0)
            report[name] += f" ({after} points after SIGTERM)"
            if res.status == 200 and b'"unavailable"' in last and after > 10:
                viol.append(f"SIGTERM {name}: {after} points after SIGTERM (not stopped promptly)")
        if name in cat.term_unary and res.status != 200:
            viol.append(f"SIGTERM {name}: the request in flight got {res.status}, not its answer")
    missing = {"t_d", "t_d_down", "t_h_queued", *cat.term_unary} - set(out)
    viol += [f"SIGTERM {n}: no answer at all" for n in sorted(missing)]
    return report, viol


# ---------------------------------------------------------------------------------------------


def pct(xs, p):
    if not xs:
        return float("nan")
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p * (len(xs) - 1))))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=180, help="load phase [s] (default 180)")
    ap.add_argument("--warmup", type=float, default=10, help="capacity/warm-up phase [s]")
    ap.add_argument("--overload", type=float, default=2.0, help="arrival rate / capacity")
    ap.add_argument("--idle", type=float, default=5, help="idle pause before the checks [s]")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--queue-depth", type=int, default=4)
    ap.add_argument("--cache-max-bytes", type=int, default=1 << 20)
    ap.add_argument("--cache-idle-secs", type=int, default=30)
    ap.add_argument("--threads", type=int, default=64, help="client threads of the open loop")
    ap.add_argument("--server", default=os.path.join(ROOT, "target/release/bearing-server"))
    ap.add_argument("--logdir", default=os.path.join(ROOT, "target/soak"))
    a = ap.parse_args()
    os.makedirs(a.logdir, exist_ok=True)
    t_start = time.monotonic()
    violations = []

    cat = Catalogue()
    print(f"[soak] references: {len(cat.grid)} grid speeds (+{len(cat.stab)} with stability), "
          f"{len(cat.unary)} other unary, {len(cat.sweeps)} sweeps; unloaded, --no-cache server")
    refs, errs, took, n = compute_references(a.server, cat, a.logdir)
    print(f"[soak] {n} references in {took:.1f} s")
    violations += errs
    judge = Judge(refs)

    log_path = os.path.join(a.logdir, "soak-server.log")
    srv = Server(a.server, log_path, [
        "--workers", str(a.workers), "--queue-depth", str(a.queue_depth),
        "--cache-max-bytes", str(a.cache_max_bytes), "--cache-idle-secs", str(a.cache_idle_secs)])
    rss_start = srv.rss_kib()
    print(f"[soak] server pid {srv.proc.pid} on {HOST}:{srv.port}, --workers {a.workers} "
          f"--queue-depth {a.queue_depth} --cache-max-bytes {a.cache_max_bytes}; "
          f"RSS {rss_start} KiB; log {log_path}")

    closed = a.workers + a.queue_depth
    cap = run_closed(srv.port, cat.pick, closed, a.warmup, judge)
    rate = a.overload * cap
    print(f"[soak] capacity (closed loop, {closed} clients, {a.warmup:.0f} s): {cap:.1f} req/s "
          f"of the mix; warm-up: open loop at {rate:.1f} req/s for {a.warmup:.0f} s")
    # The warm-up reaches the load's concurrency (client connections, bodies in flight, a full
    # cache), so that the warm RSS holds what the allocator keeps for that peak.
    run_open(srv.port, cat.pick, rate, a.warmup, a.threads, judge)
    rss_warm = srv.rss_kib()
    print(f"[soak] RSS warm {rss_warm} KiB; load: open loop at {rate:.1f} req/s for "
          f"{a.duration:.0f} s")
    # The table is of the load phase (the checks cover every phase).
    judge.by_kind.clear()
    judge.latency.clear()
    judge.sent.clear()
    judge.late_answers = 0

    rss_series = []

    def tick(t):
        rss_series.append((t, srv.rss_kib()))

    sent, wall, lag99 = run_open(srv.port, cat.pick, rate, a.duration, a.threads, judge, tick)
    print(f"[soak] load: {sent} requests in {wall:.1f} s ({sent / wall:.1f}/s), "
          f"client start lag p99 {lag99 * 1e3:.1f} ms")

    time.sleep(a.idle)
    # The gauges: jobs whose clients left may still be finishing (an RK solve runs ~0.4 s).
    gauges_ok, m = False, {}
    for _ in range(100):
        m = metrics(srv.port)
        if m.get("bearing_solves_in_flight") == 0 and m.get("bearing_solves_queued") == 0:
            gauges_ok = True
            break
        time.sleep(0.1)
    if not gauges_ok:
        violations.append(f"gauges not back to 0: in flight {m.get('bearing_solves_in_flight')}, "
                          f"queued {m.get('bearing_solves_queued')}")
    rss_after = srv.rss_kib()
    for path in ["/healthz", "/readyz"]:
        st, _ = get(srv.port, path)
        if st != 200:
            violations.append(f"{path} answered {st} after the load")
    if srv.proc.poll() is not None:
        violations.append(f"the server died (exit {srv.proc.returncode})")
    cache_bytes = m.get("bearing_cache_bytes", -1)
    if cache_bytes > a.cache_max_bytes:
        violations.append(f"cache holds {cache_bytes:.0f} bytes > bound {a.cache_max_bytes}")
    bound = rss_warm * 1.25 + 3 * a.cache_max_bytes / 1024
    if rss_after > bound:
        violations.append(f"RSS after {rss_after} KiB > bound {bound:.0f} KiB")
    internal = sum(v for k, v in m.items()
                   if k.startswith("bearing_requests_total") and 'code="internal"' in k)
    if internal:
        violations.append(f"/metrics counts {internal:.0f} internal errors")

    term_report, term_viol = sigterm_phase(srv, cat, judge)
    violations += term_viol

    with open(log_path, errors="replace") as f:
        log = f.read()
    panics = log.count("panicked")
    errors = sum(1 for line in log.splitlines() if '"level":"ERROR"' in line)
    if panics:
        violations.append(f'{panics} "panicked" in the server log')
    if errors:
        violations.append(f"{errors} ERROR lines in the server log")
    violations += judge.violations

    # ----- report
    print()
    print(f"bearing-server soak: {a.duration:.0f} s open loop at {a.overload:g}x capacity "
          f"({rate:.1f} req/s offered, {sent / wall:.1f} sent), --workers {a.workers} "
          f"--queue-depth {a.queue_depth}, {os.cpu_count()} cores (shared)")
    cols = ["200", "200 dropped", "200+deadline_exceeded", "400", "404", "405", "413", "415",
            "503", "504", "client_closed"]
    print(f"{'kind':22s} {'sent':>6s} " + " ".join(f"{c[:12]:>12s}" for c in cols) +
          f" {'other':>6s} {'p50 ms':>8s} {'p99 ms':>8s}")
    kinds = sorted(judge.sent, key=lambda k: (k.startswith("bad:"), k))
    agg = defaultdict(Counter)
    agg_lat = defaultdict(list)
    for k in kinds:
        g = "bad (all kinds)" if k.startswith("bad:") else k
        agg[g].update(judge.by_kind[k])
        agg_lat[g] += judge.latency[k]
    for g in list(dict.fromkeys("bad (all kinds)" if k.startswith("bad:") else k for k in kinds)):
        c = agg[g]
        other = sum(v for s, v in c.items() if s not in cols)
        print(f"{g:22s} {sum(c.values()):6d} " + " ".join(f"{c.get(s, 0):12d}" for s in cols) +
              f" {other:6d} {pct(agg_lat[g], .5) * 1e3:8.1f} {pct(agg_lat[g], .99) * 1e3:8.1f}")
    tot = Counter()
    for c in agg.values():
        tot.update(c)
    print(f"{'total':22s} {sum(tot.values()):6d} " + " ".join(f"{tot.get(s, 0):12d}" for s in cols))
    others = {s: v for s, v in tot.items() if s not in cols}
    if others:
        print(f"other outcomes: {others}")
    print(f"bad requests by kind: " + ", ".join(
        f"{k[4:]} {sum(judge.by_kind[k].values())}" for k in kinds if k.startswith("bad:")))
    cache = {k.replace("bearing_cache_", ""): int(v) for k, v in m.items()
             if k.startswith("bearing_cache_")}
    print(f"cache after: {cache} (bound {a.cache_max_bytes} bytes)")
    print(f"RSS [KiB]: start {rss_start}, warm {rss_warm}, after load + {a.idle:.0f} s idle "
          f"{rss_after} (bound {bound:.0f}); during the load min "
          f"{min(r for _, r in rss_series) if rss_series else -1} max "
          f"{max(r for _, r in rss_series) if rss_series else -1}")
    if len(rss_series) >= 4:
        # Least-squares slope over the second half of the load: a leak is a steady climb.
        half = [(t, r) for t, r in rss_series if t >= a.duration / 2]
        n = len(half)
        mt = sum(t for t, _ in half) / n
        mr = sum(r for _, r in half) / n
        sxx = sum((t - mt) ** 2 for t, _ in half) or 1.0
        slope = sum((t - mt) * (r - mr) for t, r in half) / sxx
        print(f"RSS over the second half of the load ({n} samples, every 2 s): "
              f"{half[0][1]} -> {half[-1][1]} KiB, slope {slope * 60:+.0f} KiB/min")
    print(f"answers read after a failed send (the server answered before reading the whole "
          f"body): {Client.early_answers}")
    print(f"tiny-timeout requests answered 200 all the same (the answer ready when the late "
          f"timer fired; equal to the reference): {judge.late_answers}")
    print(f"largest accepted numeric difference from a reference: {DIFFS.max_abs:.2e}")
    print(f"SIGTERM: {json.dumps(term_report)}")
    print(f"server log: {panics} panicked, {errors} ERROR lines, {len(log.splitlines())} lines")
    print(f"total time {time.monotonic() - t_start:.0f} s")
    if violations:
        print(f"\nVIOLATIONS: {len(violations)}")
        shown = Counter()
        for v in violations:
            key = v[:60]
            shown[key] += 1
            if shown[key] <= 3:
                print("  " + v)
        print("  (at most 3 shown per kind of message)")
        return 1
    print("\nno violations")
    return 0


if __name__ == "__main__":
    sys.exit(main())
