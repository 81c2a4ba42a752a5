"""Schemathesis hooks for the bearing server (loaded by tests/schemathesis/run.sh through
SCHEMATHESIS_HOOKS).

1. An NDJSON deserializer for POST /v1/sweep and POST /v1/bifurcation (`application/x-ndjson`):
   every line is parsed and validated against the document's own schemas — `SweepPointJson`
   (`BifurcationPointJson`) for each point, `SweepSummaryLine` (`BifurcationSummaryLine`) or
   `ErrorBody` for the last line, nothing after it, and `summary.points` equal to the number of
   point lines. The first line is handed back to schemathesis for its response-schema check
   against `SweepLine` (`BifurcationLine`).

2. The cross-field rules of the server's validation that JSON Schema cannot state (each is
   listed in the 400 description of its operation in the document). Positive (schema-valid)
   cases are mapped onto the nearest request that also satisfies them — so positive cases
   reach the computations instead of a 400 — and negative cases are left alone. The mapped
   values stay inside every per-field limit of the schema.

3. A filter for the few positive-data rejections that depend on the measured data themselves
   (a fit needs data that carry a load and leave the clearance, a free decay needs three
   peaks): generated arrays of random numbers cannot be mapped onto such data without
   inventing it. Only a 400 naming exactly that field with exactly that rule is dropped; each
   drop is counted and printed at the end of the run.

4. `timeout_ms` is capped at 3 s in every case whose value is inside its documented range, so
   no case waits for a long deadline (the server under test is started with a 2 s default).
"""

from __future__ import annotations

import atexit
import json
from collections import Counter

import jsonschema_rs
import schemathesis
from schemathesis.core.failures import Failure
from schemathesis.generation import GenerationMode

# The study's defaults (MODEL.md §10), used when a field is absent or null.
BALL_D, PITCH_D, INNER_D, OUTER_D = 0.02202, 0.09565, 0.07362, 0.11767
DEFAULT_HARMONICS = 8
MAX_POINTS = 20001
MAX_BIFURCATION_SPEEDS = 2001
# Positive /v1/attractor and /v1/bifurcation cases are kept cheap (a few hundred periods per
# speed, a handful of speeds, a few starts) so they answer well inside the 2 s deadline; the
# values stay inside the schema's limits.
CHEAP_TRANSIENT = 300
CHEAP_WINDOW = 64
CHEAP_SPEEDS = 4
CHEAP_STARTS = 2
MAX_SIMULATE_SAMPLES = 400_000.0
MAX_TIMEOUT_MS = 3_600_000
CASE_TIMEOUT_MS = 3_000

DROPPED: Counter = Counter()


def _value(d: dict, key: str, default):
    v = d.get(key)
    return default if v is None else v


# ----------------------------------------------------------------- 1. NDJSON


def _validator(raw: dict, name: str) -> jsonschema_rs.Draft202012Validator:
    # The component, with the document's other components in reach of its `$ref`s (OpenAPI
    # 3.1 schemas are JSON Schema 2020-12; jsonschema_rs comes with schemathesis).
    schema = {"$ref": f"#/components/schemas/{name}", "components": raw["components"]}
    return jsonschema_rs.Draft202012Validator(schema)


@schemathesis.deserializer("application/x-ndjson")
def ndjson(ctx, response):
    raw = ctx.operation.schema.raw_schema
    text = response.content.decode("utf-8")
    if not text.endswith("\n"):
        raise ValueError("NDJSON: the stream does not end with a newline")
    lines = [json.loads(line) for line in text.splitlines()]
    if not lines:
        raise ValueError("NDJSON: empty stream")
    names = {
        "/v1/bifurcation": ("BifurcationPointJson", "BifurcationSummaryLine"),
    }.get(ctx.operation.path, ("SweepPointJson", "SweepSummaryLine"))
    point, summary, error = (
        _validator(raw, names[0]),
        _validator(raw, names[1]),
        _validator(raw, "ErrorBody"),
    )
    *points, last = lines
    for i, p in enumerate(points):
        errors = list(point.iter_errors(p))
        if errors:
            raise ValueError(f"NDJSON line {i + 1} is not a {names[0]}: {errors[0].message}")
    if "summary" in last:
        errors = list(summary.iter_errors(last))
        if errors:
            raise ValueError(f"NDJSON last line is not a {names[1]}: {errors[0].message}")
        if last["summary"]["points"] != len(points):
            raise ValueError(
                f"NDJSON summary.points = {last['summary']['points']}, but {len(points)} point lines"
            )
    elif "error" in last:
        errors = list(error.iter_errors(last))
        if errors:
            raise ValueError(f"NDJSON last line is not an ErrorBody: {errors[0].message}")
        if not points:
            raise ValueError("NDJSON: a stream with no point ends in an error (should be a plain status)")
    else:
        errors = list(point.iter_errors(last))
        raise ValueError(
            "NDJSON: the stream ends without a summary or error line"
            + (f" (and its last line is no point: {errors[0].message})" if errors else "")
        )
    # What schemathesis checks against the 200 schema (SweepLine / BifurcationLine = point |
    # summary).
    return lines[0] if (points or "summary" in last) else last


# ----------------------------------------------------------------- 2. cross-field rules


def _fix_bearing(model):
    if not isinstance(model, dict) or not isinstance(model.get("bearing"), dict):
        return
    b = model["bearing"]
    ball = _value(b, "ball_diameter_m", BALL_D)
    if _value(b, "pitch_diameter_m", PITCH_D) <= ball:
        b["pitch_diameter_m"] = min(10.0, 2.0 * ball)  # ball ≤ 1 m: 2·ball > ball, ≤ 10 m
    inner = _value(b, "inner_race_diameter_m", INNER_D)
    if _value(b, "outer_race_diameter_m", OUTER_D) <= inner:
        b["inner_race_diameter_m"] = inner
        b["outer_race_diameter_m"] = min(10.0, 2.0 * inner)  # inner < 10 m by the schema


def _fix_defects(model):
    """MODEL.md §11: `defect` and `defects` are exclusive, and a ball defect's index is below
    the bearing's ball count (8 unless given)."""
    if not isinstance(model, dict):
        return
    if model.get("defect") is not None and model.get("defects") is not None:
        del model["defect"]
    b = model.get("bearing")
    balls = _integral(b.get("balls")) if isinstance(b, dict) else None
    if balls is None or balls < 3:
        balls = 8
    listed = model.get("defects") if isinstance(model.get("defects"), list) else []
    for d in listed + [model.get("defect")]:
        if isinstance(d, dict):
            ball = _integral(d.get("ball"))
            if ball is not None and ball >= 0:
                # The server reads integral floats (64.0) as integers, so both forms are mapped.
                d["ball"] = ball % balls


def _fix_compare(body: dict):
    """`/v1/compare`'s general form: `models` (2..=6, the schema's bounds) excludes `model`,
    names are unique and not blank, each model's defects as for a single model; without
    `models` the general form's options are refused, so they are dropped. Cost: one solve per
    model (an RK line fit for a several-base model, about a second), at most six."""
    models = body.get("models")
    if not isinstance(models, list):
        for k in ("max_lines", "floor", "ratio"):
            body.pop(k, None)
        return
    body.pop("model", None)
    seen = set()
    for i, m in enumerate(models):
        if not isinstance(m, dict):
            continue
        name = m.get("name")
        if not isinstance(name, str) or not name.strip() or name in seen:
            name = f"m{i}"
        m["name"] = name
        seen.add(name)
        _fix_bearing(m.get("model"))
        _fix_defects(m.get("model"))


def _integral(v):
    """An integer field's value as an int: ints, and floats with an integral value (the
    server accepts `3.0` for 3); None for anything else."""
    if isinstance(v, bool):
        return None
    if isinstance(v, int):
        return v
    if isinstance(v, float) and v.is_integer():
        return int(v)
    return None


def _fix_samples(body):
    k = _value(body, "harmonics", DEFAULT_HARMONICS)
    n = body.get("samples")
    if n is not None and n < 4 * k + 2:
        body["samples"] = 4 * k + 2  # ≤ 514 ≤ 65536


def _fix_range(body, lo_default=None, hi_default=None, max_points=MAX_POINTS):
    lo = _value(body, "from_rpm", lo_default)
    hi = _value(body, "to_rpm", hi_default)
    step = _value(body, "step_rpm", 25.0)
    if lo is None or hi is None:
        return
    if lo > hi:
        lo, hi = hi, lo
    if lo == hi:
        lo, hi = (lo, lo + 1.0) if lo <= 99_999.0 else (lo - 1.0, lo)
    if (hi - lo) / step + 1 > max_points - 1:
        step = (hi - lo) / 100.0
    body["from_rpm"], body["to_rpm"], body["step_rpm"] = lo, hi, step


def _multi_base(model) -> bool:
    """Whether a model leaves the study's form (unbalance, a non-outer or a second defect)."""
    if not isinstance(model, dict):
        return False
    rotor = model.get("rotor")
    if isinstance(rotor, dict) and rotor.get("unbalance_kg_m"):
        return True
    defects = model.get("defects")
    if isinstance(defects, list) and defects:
        return True
    d = model.get("defect")
    return isinstance(d, dict) and d.get("race") not in (None, "outer")


def _same_length(d, keys):
    arrays = [d.get(k) for k in keys]
    if all(isinstance(a, list) for a in arrays):
        n = min(len(a) for a in arrays)
        for k in keys:
            d[k] = d[k][:n]


def _fix_coefficients(c):
    if isinstance(c, dict) and isinstance(c.get("x"), dict) and isinstance(c.get("y"), dict):
        arrays = [c[d][k] for d in ("x", "y") for k in ("cos", "sin")]
        if all(isinstance(a, list) for a in arrays):
            n = min(len(a) for a in arrays)
            for d in ("x", "y"):
                for k in ("cos", "sin"):
                    c[d][k] = c[d][k][:n]


def _fix_increasing(body):
    t = body.get("time_s")
    if isinstance(t, list) and all(isinstance(v, (int, float)) for v in t):
        s = sorted(t)
        if any(b <= a for a, b in zip(s, s[1:])):
            s = [float(i) for i in range(len(t))]
        body["time_s"] = s


def _fix_attractor_options(o):
    if not isinstance(o, dict):
        return
    lo = min(_value(o, "transient_periods_min", 100), CHEAP_TRANSIENT)
    o["transient_periods_min"] = lo
    o["transient_periods_max"] = max(lo, min(_value(o, "transient_periods_max", CHEAP_TRANSIENT), CHEAP_TRANSIENT))
    p = _value(o, "max_period", 16)
    o["window_periods"] = max(32, 3 * p, min(_value(o, "window_periods", CHEAP_WINDOW), CHEAP_WINDOW))
    o["lyapunov_warmup_periods"] = min(_value(o, "lyapunov_warmup_periods", 16), 32)
    if o.get("rtol") is not None and o["rtol"] < 1e-10:
        o["rtol"] = 1e-10


def _cheap_attractor(body: dict):
    if not isinstance(body.get("options"), dict):
        body["options"] = {}
    _fix_attractor_options(body["options"])
    m = body.get("multistart")
    if isinstance(m, dict):
        m["count"] = min(_value(m, "count", CHEAP_STARTS), CHEAP_STARTS)


def _map_positive(path: str, body: dict):
    _fix_bearing(body.get("model"))
    _fix_defects(body.get("model"))
    if path in ("/v1/solve", "/v1/sweep", "/v1/spectrum", "/v1/compare"):
        _fix_samples(body)
    if path == "/v1/compare":
        _fix_compare(body)
    if path == "/v1/solve":
        _fix_coefficients(body.get("initial_guess"))
        # line_orders: one order per base of the model (a 400 otherwise, which the schema cannot
        # say), each in 0..=512 (MAX_LINE_ORDER; the schema gives no item bounds).
        lo = body.get("line_orders")
        if isinstance(lo, list):
            if _multi_base(body.get("model")) or not lo:
                del body["line_orders"]
            else:
                body["line_orders"] = [min(max(int(v), 0), 512) if isinstance(v, (int, float)) and not isinstance(v, bool) else 0 for v in lo[:3]]
        # truncation_tolerance (issue 14) applies to HB of a one-base model only (a 400 otherwise).
        if body.get("truncation_tolerance") is not None and body.get("method") not in (None, "hb"):
            del body["truncation_tolerance"]
    elif path == "/v1/sweep":
        _fix_range(body)
        if _multi_base(body.get("model")):
            # A multi-base sweep point is an RK line fit (~0.3-1 s): a few speeds.
            lo, hi = body.get("from_rpm"), body.get("to_rpm")
            if lo is not None and hi is not None:
                body["step_rpm"] = max(_value(body, "step_rpm", 25.0), (hi - lo) / (CHEAP_SPEEDS - 1))
    elif path == "/v1/attractor":
        _cheap_attractor(body)
    elif path == "/v1/bifurcation":
        _fix_range(body, max_points=MAX_BIFURCATION_SPEEDS)
        lo, hi = body.get("from_rpm"), body.get("to_rpm")
        if lo is not None and hi is not None:
            body["step_rpm"] = max(_value(body, "step_rpm", 25.0), (hi - lo) / (CHEAP_SPEEDS - 1))
        _cheap_attractor(body)
    elif path == "/v1/resonance":
        _fix_range(body, 1000.0, 6000.0)
    elif path == "/v1/spectrum" and isinstance(body.get("signal"), dict):
        _same_length(body["signal"], ("x", "y"))
    elif path == "/v1/simulate":
        fs = _value(body, "sample_rate_hz", 16384.0)
        if _value(body, "duration_s", 0.25) * fs > MAX_SIMULATE_SAMPLES:
            body["duration_s"] = 0.999 * MAX_SIMULATE_SAMPLES / fs
    elif path == "/v1/damping/fit":
        _same_length(body, ("time_s", "displacement_m"))
        _fix_increasing(body)
    elif path == "/v1/stiffness/fit":
        m = body.get("measurements")
        if body.get("fit_clearance") and isinstance(m, list) and len(m) < 3:
            body["fit_clearance"] = False


@schemathesis.hook
def map_case(context, case):
    body = case.body
    if not isinstance(body, dict):
        return case
    t = body.get("timeout_ms")
    # An integer, also written as 26004.0 (JSON Schema's `integer` includes it).
    integral = isinstance(t, (int, float)) and not isinstance(t, bool) and float(t).is_integer()
    if integral and CASE_TIMEOUT_MS < t <= MAX_TIMEOUT_MS:
        body["timeout_ms"] = CASE_TIMEOUT_MS
    meta = case.meta
    if meta is not None and meta.generation.mode == GenerationMode.POSITIVE:
        _map_positive(case.operation.path, body)
    return case


# ----------------------------------------------------------------- 3. data-dependent rules

# (path, field, a phrase of the server's message): rules on the data themselves.
DATA_RULES = [
    ("/v1/stiffness/fit", "measurements", "carry no load"),
    ("/v1/stiffness/fit", "measurements", "inside the clearance"),
    ("/v1/stiffness/fit", "measurements", "every displacement is 0"),
    ("/v1/stiffness/fit", "measurements", "cannot separate"),
    ("/v1/damping/fit", "displacement_m", "complete positive peaks"),
    # A model with unbalance, inner-race or ball defects has several base frequencies (rk_fit):
    # no truncation estimate to meet.
    ("/v1/solve", "truncation_tolerance", "one-base model only"),
]


@schemathesis.hook
def filter_failure(context, failure: Failure, case, response) -> bool:
    if failure.code != "ST202" or response.status_code != 400:
        return True
    try:
        err = json.loads(response.content)["error"]
    except (ValueError, KeyError, TypeError):
        return True
    for path, field, phrase in DATA_RULES:
        if case.operation.path == path and err.get("field") == field and phrase in err.get("message", ""):
            DROPPED[f"{path} {field}: {phrase}"] += 1
            return False
    return True


@atexit.register
def _report():
    if DROPPED:
        print("\nPositive cases refused for a data-dependent rule (documented 400s, not counted as failures):")
        for k, n in sorted(DROPPED.items()):
            print(f"  {n:4d}  {k}")
