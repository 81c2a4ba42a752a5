"""The dashboard (`GET /`) in a real browser: headless Debian chromium driven by selenium.

Run by tests/browser/run.sh, which starts two servers and passes their base URLs:
  API  (BROWSER_API):  the server under test, started with `--cors-origin <PAGE origin>`;
  PAGE (BROWSER_PAGE): a second server without `--cors-origin`, the "other origin".
Checks what issue 13 asks the test to show: the page loads; the default sweep 1000→6000 rpm is
drawn point by point while the stream is open and the plotted count equals the stream's; Stop
drops a long sweep and the server's work stops (/metrics); one speed's orbit and spectrum are
drawn (and agree with the coefficients the API returns); a bad field shows the server's own
message beside it; every other view works; the page from another origin works with
--cors-origin and is refused without it; no JavaScript console error anywhere. Screenshots go to
BROWSER_OUT (target/browser/). Prints one line per check and a closing "N passed, M failed";
exits 1 on any failure.
"""

import json
import math
import os
import re
import sys
import tempfile
import time
import traceback
import urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By

API = os.environ["BROWSER_API"]
PAGE = os.environ["BROWSER_PAGE"]
OUT = os.environ.get("BROWSER_OUT", "target/browser")
CHROME = os.environ.get("CHROMIUM", "/usr/bin/chromium")
DRIVER = os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver")

passed = 0
failed = 0


def check(name, ok, detail="", show=False):
    global passed, failed
    if ok:
        passed += 1
        print(f"ok   {name}" + (f" ({detail})" if show else ""))
    else:
        failed += 1
        print(f"FAIL {name}: {detail}")
    return ok


def http_json(url, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, headers={"content-type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def sweep_lines(body):
    """The NDJSON lines of POST /v1/sweep, read directly (the reference count)."""
    req = urllib.request.Request(
        API + "/v1/sweep", data=json.dumps(body).encode(), headers={"content-type": "application/json"}
    )
    with urllib.request.urlopen(req, timeout=120) as r:
        return [json.loads(line) for line in r.read().decode().splitlines() if line.strip()]


def metric(name):
    """The value of an unlabelled metric in the API server's /metrics."""
    with urllib.request.urlopen(API + "/metrics", timeout=10) as r:
        text = r.read().decode()
    m = re.search(rf"^{name} (\S+)$", text, re.M)
    return float(m.group(1)) if m else None


def browser():
    o = webdriver.ChromeOptions()
    o.binary_location = CHROME
    for a in (
        "--headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
        "--disable-background-networking --disable-component-update --disable-sync "
        "--disable-dev-shm-usage --window-size=1280,800"
    ).split():
        o.add_argument(a)
    o.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="bearing-chromium-"))
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(options=o, service=Service(DRIVER))


d = browser()


def js(expr):
    return d.execute_script("return " + expr)


def wait(expr, timeout=30.0, every=0.05):
    t0 = time.time()
    while time.time() - t0 < timeout:
        v = js(expr)
        if v:
            return v
        time.sleep(every)
    return js(expr)


def shot(name):
    d.save_screenshot(os.path.join(OUT, name + ".png"))


def console_errors(step, allowed=()):
    """Fails the step on any SEVERE console entry but the `allowed` patterns: the network
    errors a step provokes on purpose (a 400 it submits, a refused cross-origin fetch), which
    must then have been logged (so the log is known to be read)."""
    bad = []
    seen = 0
    for e in d.get_log("browser"):
        if e.get("level") != "SEVERE":
            continue
        if any(re.search(p, e.get("message", "")) for p in allowed):
            seen += 1
            continue
        bad.append(e.get("message"))
    check(f"{step}: no console error", not bad, "; ".join(bad))
    if allowed:
        check(f"{step}: the provoked error is in the console log", seen > 0, allowed)


def set_value(el, text):
    el.clear()
    el.send_keys(text)


def tab(view):
    d.find_element(By.ID, "tab-" + view).click()
    wait(f"!document.getElementById('view-{view}').hidden")


def step(fn):
    try:
        fn()
    except Exception:  # a broken step is one failure; the others still run
        check(fn.__name__, False, traceback.format_exc())


def load_page():
    d.get(API + "/")
    check("GET / loads the dashboard", "dashboard" in d.title.lower(), d.title)
    check("window.dash is set up", js("typeof window.dash === 'object' && window.dash.sweepRuns === 0"))
    check("the model panel has the 6312 defaults", js("document.getElementById('m-bearing-balls').value") == "8")
    check("uPlot loaded from the server", js("typeof uPlot === 'function'"))
    console_errors("load")


def default_sweep():
    tab("runup")
    # The default form at a 5 rpm step: the stream must outlast several of the page's 40 ms
    # redraw delays. At the default 25 rpm the healthy sweep's 402 points stream in ~50 ms,
    # and in one CI run the chart grew in two steps only (107, then all 402).
    form = d.find_element(By.ID, "runup-form")
    set_value(form.find_element(By.NAME, "step_rpm"), "5")
    before = metric("bearing_sweep_points_total")
    d.find_element(By.ID, "runup-run").click()
    check("the sweep stream opens", wait("window.dash.streamOpen || window.dash.sweepDone", 20))
    wait("window.dash.sweepDone", 120)
    s = js("window.dash.summary")
    draws = js("window.dash.draws")
    plotted = js("window.dash.pointsPlotted")
    received = js("window.dash.pointsReceived")
    check("the default sweep ends with a summary", s is not None, js("document.getElementById('runup-status').textContent"))
    n = s["points"] if s else -1
    during = [x for x in draws if x["open"] and 0 < x["plotted"] < n]
    check(
        "points are drawn while the stream is still open",
        len(during) >= 1,
        f"{len(during)} of {len(draws)} redraws with the stream open and part of the points",
        show=True,
    )
    check("the chart grew in several steps", len({x["plotted"] for x in draws}) >= 3, draws)
    ref = sweep_lines({"from_rpm": 1000, "to_rpm": 6000, "step_rpm": 5, "direction": "up_down"})
    stream_points = sum(1 for line in ref if "summary" not in line and "error" not in line)
    check(
        "plotted count = stream's point lines = summary.points",
        plotted == received == n == stream_points,
        f"plotted {plotted}, received {received}, summary {n}, stream {stream_points}",
        show=True,
    )
    after = metric("bearing_sweep_points_total")
    check("the server counted the page's points", after - before >= n, f"{before} -> {after}, {n}")
    text = js("document.getElementById('runup-side').textContent")
    check("resonances and linear estimates listed", "Linearised" in text and "peak" in text, text[:200])
    shot("runup")
    set_value(form.find_element(By.NAME, "step_rpm"), "25")
    console_errors("default sweep")


def stop_sweep():
    tab("runup")
    form = d.find_element(By.ID, "runup-form")
    set_value(form.find_element(By.NAME, "step_rpm"), "1")
    before = metric("bearing_sweep_points_total")
    d.find_element(By.ID, "runup-run").click()
    wait("window.dash.pointsReceived >= 30", 30)
    busy = metric("bearing_solves_in_flight")
    check("the long sweep is running on the server", busy is not None and busy >= 1, busy)
    d.find_element(By.ID, "runup-stop").click()
    check("Stop ends the page's stream", wait("window.dash.sweepDone && !window.dash.streamOpen", 10))
    status = js("document.getElementById('runup-status').textContent")
    check("the page says it stopped", status.startswith("Stopped"), status)
    got = js("window.dash.pointsReceived")
    idle = False
    t0 = time.time()
    while time.time() - t0 < 10:
        if metric("bearing_solves_in_flight") == 0:
            idle = True
            break
        time.sleep(0.1)
    check("/metrics: no solve in flight after Stop", idle, metric("bearing_solves_in_flight"))
    p1 = metric("bearing_sweep_points_total")
    time.sleep(1.5)
    p2 = metric("bearing_sweep_points_total")
    total = 2 * 5001
    check("/metrics: sweep points stop rising", p1 == p2, f"{p1} -> {p2}")
    # The server may run ahead of the reader by what the socket buffers and the stream's
    # 4-point channel hold (a few hundred points), never the rest of the 10 002. How many the
    # page itself read before its Stop took effect depends on how fast the engine and the
    # browser are (2921 of them once in CI, the server 77 ahead), so the bound is on the
    # server's lead over the page, not on a share of the sweep.
    ahead = p2 - before - got
    check(
        "/metrics: the server stopped within a few hundred points of the page's last",
        p2 - before < total and ahead < 1000,
        f"{p2 - before} of {total} (page read {got}, server {ahead} ahead)",
        show=True,
    )
    shot("runup-stopped")
    set_value(form.find_element(By.NAME, "step_rpm"), "25")
    console_errors("stop")


def series_at(s, theta):
    return s["mean"] + sum(
        c * math.cos((k + 1) * theta) + si * math.sin((k + 1) * theta) for k, (c, si) in enumerate(zip(s["cos"], s["sin"]))
    )


def steady_state():
    tab("steady")
    d.find_element(By.ID, "steady-run").click()
    st = wait("window.dash.steady", 30)
    check("the solve is drawn", bool(st), js("document.getElementById('steady-status').textContent"))
    if not st:
        return
    check("orbit drawn (a non-empty series)", st["orbitPoints"] > 100, st)
    check("x(t), y(t) drawn", st["timePoints"] > 100, st)
    check("line spectrum drawn with labels", st["spectrumLines"] > 0 and "VC/BPFO" in st["labels"], st)
    for host in ("steady-orbit", "steady-time", "steady-spectrum"):
        check(f"{host} has a canvas", js(f"!!document.querySelector('#{host} canvas')"))
    # The orbit's extent against the coefficients of an independent REST solve.
    code, r = http_json(API + "/v1/solve", {"speed_rpm": 3000, "stability": True})
    mu = r["length_scale_m"] * 1e6
    ys = [series_at(r["coefficients"]["y"], 2 * math.pi * i / 3600) * mu for i in range(3601)]
    lo, hi = st["orbitRangeUm"]["y"]
    # The page samples 361 points a period, this 3601: their extremes differ by less than the
    # curvature over half a 1° step, far below 1e-3 of the orbit's extent here.
    span = max(ys) - min(ys)
    check(
        "orbit extent matches the API's coefficients",
        code == 200 and abs(lo - min(ys)) < 1e-3 * span + 1e-9 and abs(hi - max(ys)) < 1e-3 * span + 1e-9,
        f"page y [{lo}, {hi}] vs [{min(ys)}, {max(ys)}]",
    )
    info = js("document.getElementById('steady-info').textContent")
    check("truncation estimate and stability shown", "truncation estimate" in info and "stable" in info, info[:200])
    shot("steady")
    console_errors("steady state")


def bad_field():
    tab("steady")
    balls = d.find_element(By.ID, "m-bearing-balls")
    set_value(balls, "2")
    d.find_element(By.ID, "steady-run").click()
    wait("document.querySelector('[data-error-for=\"model.bearing.balls\"]')", 20)
    code, body = http_json(API + "/v1/solve", {"speed_rpm": 3000, "model": {"bearing": {"balls": 2}}})
    want = body["error"]["message"]
    span = js("document.querySelector('[data-error-for=\"model.bearing.balls\"]')?.textContent")
    same_row = js(
        "(() => { const s = document.querySelector('[data-error-for=\"model.bearing.balls\"]');"
        " return !!s && s.closest('.mf') === document.getElementById('m-bearing-balls').closest('.mf'); })()"
    )
    check("the server refuses balls = 2 naming the field", code == 400 and body["error"]["field"] == "model.bearing.balls", body)
    check("the server's message is beside the balls input", span == want and same_row, f"{span!r} vs {want!r}")
    check("the input is marked invalid", "invalid" in balls.get_attribute("class"))
    js("document.getElementById('m-bearing-balls').scrollIntoView()")
    shot("bad-field")
    set_value(balls, "x")
    d.find_element(By.ID, "steady-run").click()
    span = wait("document.querySelector('[data-error-for=\"model.bearing.balls\"]')?.textContent", 5)
    check("a non-number is refused in the page, beside the field", span and "number" in span, span)
    d.find_element(By.ID, "model-reset").click()
    console_errors("bad field", allowed=[r"status of 400"])


def other_views():
    tab("compare")
    d.find_element(By.ID, "compare-run").click()
    ok = wait("document.getElementById('compare-status').classList.contains('ok')", 30)
    check("compare drawn", ok and js("!!document.querySelector('#compare-chart canvas')"), js("document.getElementById('compare-status').textContent"))
    check("compare lists the ratios", "ratio" in js("document.getElementById('compare-side').textContent"))
    shot("compare")
    console_errors("compare")

    tab("signal")
    _, f = http_json(API + "/v1/frequencies", {"speed_rpm": 3000})
    vc = f["vc_hz"]
    rate = 8192.0
    path = os.path.join(OUT, "signal.csv")
    with open(path, "w") as fh:
        fh.write("time_s,x,y\n")
        for i in range(8192):
            t = i / rate
            fh.write(f"{t:.9f},{math.sin(2 * math.pi * vc * t):.9f},{0.3 * math.sin(4 * math.pi * vc * t):.9f}\n")
    d.find_element(By.ID, "signal-file").send_keys(os.path.abspath(path))
    wait("document.getElementById('signal-status').classList.contains('ok')", 10)
    d.find_element(By.ID, "signal-run").click()
    ok = wait("document.getElementById('signal-status').textContent.includes('peaks')", 30)
    peaks = js("document.getElementById('signal-peaks').textContent")
    check("an uploaded signal's spectrum is labelled", ok and "VC/BPFO" in peaks and "2VC/2BPFO" in peaks, peaks[:200])
    shot("signal")
    console_errors("signal")

    tab("ident")
    d.find_element(By.ID, "stiff-run").click()
    ok = wait("document.getElementById('stiff-status').classList.contains('ok')", 30)
    check("stiffness fit with its interval", ok and "95 % interval" in js("document.getElementById('stiff-result').textContent"))
    decay = os.path.abspath("tests/data/free_decay.csv")
    d.find_element(By.ID, "damp-file").send_keys(decay)
    wait("document.querySelector('[name=decay]').value.length > 1000", 10)
    d.find_element(By.ID, "damp-run").click()
    ok = wait("document.getElementById('damp-status').classList.contains('ok')", 30)
    check("damping fit with its interval", ok and "95 % interval" in js("document.getElementById('damp-result').textContent"))
    shot("ident")
    console_errors("identification")


def downloads_and_model_json():
    # Capture what the page would save (app.js saves through Charts.download).
    js("(() => { window.__saved = []; Charts.download = (name, content) => window.__saved.push([name, content]); return 1; })()")
    tab("runup")
    view = d.find_element(By.ID, "view-runup")
    for b in view.find_elements(By.CSS_SELECTOR, ".downloads button"):
        b.click()
    saved = js("window.__saved")
    names = [n for n, _ in saved]
    csv = next((c for n, c in saved if n.endswith(".csv")), "")
    n = (js("window.dash.summary") or {}).get("points", -1)
    check("run-up CSV: a header and one row per plotted point", len(csv.strip().splitlines()) == js("window.dash.pointsReceived") + 1, f"{len(csv.splitlines())} lines, {names}")
    pngs = [c for n, c in saved if n.endswith(".png")]
    check("run-up PNG: the chart as a PNG image", len(pngs) == 1 and pngs[0].startswith("data:image/png;base64,") and len(pngs[0]) > 20000, [len(p) for p in pngs])
    js_saved = next((c for n, c in saved if n.endswith(".json")), "{}")
    check("run-up JSON: the stream's points", isinstance(json.loads(js_saved).get("points"), list), names)
    for v in ("steady", "compare", "signal", "ident"):
        js("window.__saved = []")
        tab(v)
        if v == "steady":  # the bad-field step left it without a result
            d.find_element(By.ID, "steady-run").click()
            wait("window.dash.steady", 30)
        for b in d.find_element(By.ID, "view-" + v).find_elements(By.CSS_SELECTOR, ".downloads button"):
            b.click()
        kinds = sorted({n.rsplit(".", 1)[1] for n, _ in js("window.__saved")})
        check(f"{v}: CSV, JSON and PNG downloads", kinds == ["csv", "json", "png"], kinds)
    # Load a model file, then Save returns it.
    path = os.path.abspath(os.path.join(OUT, "model-in.json"))
    model = {"bearing": {"balls": 9, "radial_clearance_m": 3e-6}, "rotor": {"damping_n_s_per_m": 150}, "defect": {"depth_m": 5e-5}}
    with open(path, "w") as fh:
        json.dump(model, fh)
    js("document.getElementById('model-load').hidden = false")
    d.find_element(By.ID, "model-load").send_keys(path)
    wait("document.getElementById('model-status').textContent.startsWith('Loaded')", 5)
    check("Load JSON fills the panel", js("document.getElementById('m-bearing-balls').value") == "9" and js("document.getElementById('m-defect-on').checked"))
    js("window.__saved = []")
    d.find_element(By.ID, "model-save").click()
    saved = json.loads(js("window.__saved[0][1]"))
    check(
        "Save JSON gives the loaded values back with the other defaults",
        saved["bearing"]["balls"] == 9 and saved["bearing"]["radial_clearance_m"] == 3e-6 and saved["rotor"]["damping_n_s_per_m"] == 150
        and saved["defect"]["depth_m"] == 5e-5 and saved["bearing"]["pitch_diameter_m"] == 0.09565,
        saved,
    )
    with open(path, "w") as fh:
        json.dump({"bearing": {"ballz": 9}}, fh)
    d.find_element(By.ID, "model-load").send_keys(path)
    msg = wait("document.getElementById('model-status').classList.contains('error') && document.getElementById('model-status').textContent", 5)
    check("Load JSON names an unknown field", bool(msg) and "bearing.ballz" in msg, msg)
    d.find_element(By.ID, "model-reset").click()
    js("document.getElementById('model-load').hidden = true")
    console_errors("downloads and model JSON")


def cross_origin():
    # PAGE serves the same page; API allows PAGE's origin (--cors-origin).
    d.get(f"{PAGE}/?api={API}#steady")
    d.find_element(By.ID, "steady-run").click()
    st = wait("window.dash.steady", 30)
    check("from another origin with --cors-origin: the solve is drawn", bool(st), js("document.getElementById('steady-status').textContent"))
    shot("cross-origin-allowed")
    console_errors("cross-origin allowed")
    # The reverse: the page of API calling PAGE, which has no --cors-origin: refused.
    d.get(f"{API}/?api={PAGE}#steady")
    d.find_element(By.ID, "steady-run").click()
    msg = wait("document.getElementById('steady-status').classList.contains('error') && document.getElementById('steady-status').textContent", 30)
    check("without --cors-origin the browser refuses and the page says so", bool(msg) and "Cannot reach the API" in msg and "--cors-origin" in msg, msg)
    check("no chart drawn from a refused fetch", js("window.dash.steady") is None)
    check("the charts show the error, not a blank", "No result" in js("document.getElementById('steady-orbit').textContent"))
    shot("cross-origin-refused")
    console_errors("cross-origin refused", allowed=[r"CORS policy", r"net::ERR_FAILED", r"Failed to fetch"])


t0 = time.time()
os.makedirs(OUT, exist_ok=True)
try:
    for s in (load_page, default_sweep, stop_sweep, steady_state, bad_field, other_views, downloads_and_model_json, cross_origin):
        step(s)
finally:
    d.quit()
print(f"browser test: {passed} passed, {failed} failed ({time.time() - t0:.1f} s; screenshots in {OUT}/)")
sys.exit(1 if failed else 0)
