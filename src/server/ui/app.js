"use strict";
// The lab dashboard: a client of the REST API only (same origin, or `?api=http://host:port`).
// The model panel builds the `model` object of every request; each view posts its request,
// draws the answer with uPlot (charts.js) and shows a 400's message beside the field it names.
// `window.dash` exposes the state the browser test (tests/browser/) reads.

const $ = (sel, root) => (root || document).querySelector(sel);
const $$ = (sel, root) => Array.from((root || document).querySelectorAll(sel));

const dash = (window.dash = {
  streamOpen: false, // a sweep's response body is being read
  pointsReceived: 0, // sweep points read from the stream
  pointsPlotted: 0, // sweep points in the chart's data
  sweepRuns: 0, // sweeps started
  sweepDone: false, // the current sweep ended (summary, error or stop)
  summary: null, // the last sweep's summary line
  draws: [], // the current sweep's redraws: {plotted, received, open}
  steady: null, // {orbitPoints, timePoints, spectrumLines}
  errors: [], // messages shown, newest last
});

// ---------------------------------------------------------------- numbers and units

/** `v` with `digits` significant digits, exponent form outside [1e-3, 1e6). */
function num(v, digits = 4) {
  if (v === null || v === undefined) return "–";
  if (!Number.isFinite(v)) return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(digits - 1).replace("e+", "e");
  return String(Number(v.toPrecision(digits)));
}
const withUnit = (v, unit, digits) => `${num(v, digits)} ${unit}`;
/** A default as the input shows it (round-trips exactly). */
function inputText(v) {
  if (typeof v !== "number") return String(v);
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential().replace("e+", "e");
  return String(v);
}

// ---------------------------------------------------------------- the API

const apiInput = $("#api-base");
{
  const q = new URLSearchParams(location.search).get("api");
  if (q) apiInput.value = q;
}
const apiBase = () => apiInput.value.trim().replace(/\/+$/, "");
const apiName = () => apiBase() || location.origin;

class ApiError extends Error {
  constructor(message, field, status, code) {
    super(message);
    this.field = field || null;
    this.status = status || null;
    this.code = code || null;
  }
}

function networkError(e) {
  return new ApiError(
    `Cannot reach the API at ${apiName()} (${e.message}). From another origin the server must ` +
      `allow this page's origin: start it with --cors-origin ${location.origin}.`
  );
}

async function errorOf(res) {
  let body = null;
  try {
    body = await res.json();
  } catch (_) {
    /* not JSON */
  }
  const e = body && body.error;
  if (e) return new ApiError(e.message, e.field, res.status, e.code);
  return new ApiError(`HTTP ${res.status} ${res.statusText} from ${apiName()}`, null, res.status);
}

async function post(path, body, signal) {
  let res;
  try {
    res = await fetch(apiBase() + path, {
      method: "POST",
      headers: { "content-type": "application/json", accept: "application/json" },
      body: JSON.stringify(body),
      signal,
    });
  } catch (e) {
    if (e.name === "AbortError") throw e;
    throw networkError(e);
  }
  if (!res.ok) throw await errorOf(res);
  return res.json();
}

async function checkApi() {
  const st = $("#api-status");
  try {
    const res = await fetch(apiBase() + "/healthz");
    st.textContent = res.ok ? "" : `API ${apiName()}: HTTP ${res.status}`;
    st.title = "";
  } catch (e) {
    st.textContent = `API unreachable: ${apiName()}`;
    st.title = networkError(e).message;
  }
}
$("#api-form").addEventListener("submit", (e) => {
  e.preventDefault();
  checkApi();
});
apiInput.addEventListener("change", checkApi);

// ---------------------------------------------------------------- errors beside fields

/** Removes the error marks in `roots`. */
function clearErrors(...roots) {
  for (const root of roots) {
    $$(".field-error", root).forEach((n) => n.remove());
    $$(".invalid", root).forEach((n) => n.classList.remove("invalid"));
  }
}

/** Marks the input whose `data-field` is `field` (or its nearest named parent path). */
function markField(field, message, roots) {
  let path = field;
  while (path) {
    for (const root of roots) {
      const input = root.querySelector(`[data-field="${CSS.escape(path)}"]`);
      if (input) {
        input.classList.add("invalid");
        const span = document.createElement("span");
        span.className = "field-error";
        span.setAttribute("role", "alert");
        span.dataset.errorFor = path;
        span.textContent = path === field ? message : `${field}: ${message}`;
        const holder = input.closest(".mf") || input.closest("label") || input.parentElement;
        holder.appendChild(span);
        return true;
      }
    }
    const cut = Math.max(path.lastIndexOf("."), path.lastIndexOf("["));
    path = cut > 0 ? path.slice(0, cut) : "";
  }
  return false;
}

function setStatus(el, text, kind) {
  el.textContent = text;
  el.className = "status" + (kind ? " " + kind : "");
}

/** Shows `err` in `statusEl` and beside its field within `roots`. */
function showError(statusEl, err, roots) {
  const msg = err.field ? `${err.field}: ${err.message}` : err.message;
  if (err.field) markField(err.field, err.message, roots);
  setStatus(statusEl, msg, "error");
  dash.errors.push(msg);
}

// ---------------------------------------------------------------- the model panel

const DEFECT_DEFAULT = { center: 1.5 * Math.PI, span: Math.PI / 64 };
// One line per model field: [JSON name, label, unit, the study's value, kind, choices].
const MODEL_GROUPS = [
  {
    key: "bearing",
    title: "Bearing (SKF 6312)",
    fields: [
      ["balls", "Balls Z", "", 8, "int"],
      ["ball_diameter_m", "Ball diameter d", "m", 0.02202],
      ["pitch_diameter_m", "Pitch diameter D", "m", 0.09565],
      ["inner_race_diameter_m", "Inner raceway Dᵢ", "m", 0.07362],
      ["outer_race_diameter_m", "Outer raceway Dₒ", "m", 0.11767],
      ["contact_angle_rad", "Contact angle α", "rad", 0],
      ["contact_stiffness_n_per_m1_5", "Contact stiffness K_c", "N/m^1.5", 7.26e9],
      ["radial_clearance_m", "Radial clearance 2δ₀", "m", 2e-6],
    ],
  },
  {
    key: "rotor",
    title: "Rotor (per bearing)",
    fields: [
      ["mass_kg", "Mass m", "kg", 22],
      ["load_n", "Load W", "N", (44 * 9.80665) / 2],
      ["damping_n_s_per_m", "Damping c", "N·s/m", 200],
      ["extra_horizontal_stiffness_n_per_m", "Extra horizontal spring", "N/m", 0],
    ],
  },
  {
    key: "defect",
    title: "Outer-race defect",
    optional: true,
    fields: [
      ["race", "Race", "", "outer", "choice", ["outer"]],
      ["center_rad", "Centre angle", "rad", DEFECT_DEFAULT.center],
      ["span_rad", "Span", "rad", DEFECT_DEFAULT.span],
      ["depth_m", "Depth", "m", 1e-4],
    ],
  },
];

const modelForm = $("#model-form");

function buildModelPanel() {
  for (const g of MODEL_GROUPS) {
    const fs = document.createElement("fieldset");
    const lg = document.createElement("legend");
    if (g.optional) {
      const cb = document.createElement("input");
      cb.type = "checkbox";
      cb.id = `m-${g.key}-on`;
      cb.dataset.field = `model.${g.key}`;
      cb.addEventListener("change", () => enableGroup(g));
      const l = document.createElement("label");
      l.htmlFor = cb.id;
      l.textContent = ` ${g.title}`;
      lg.append(cb, l);
    } else lg.textContent = g.title;
    fs.appendChild(lg);
    for (const [name, label, unit, , kind, choices] of g.fields) {
      const row = document.createElement("div");
      row.className = "mf";
      const id = `m-${g.key}-${name}`;
      const l = document.createElement("label");
      l.htmlFor = id;
      l.innerHTML = "";
      l.append(label);
      if (unit) {
        const u = document.createElement("span");
        u.className = "unit";
        u.textContent = ` [${unit}]`;
        l.appendChild(u);
      }
      let input;
      if (kind === "choice") {
        input = document.createElement("select");
        for (const c of choices) input.add(new Option(c, c));
      } else {
        input = document.createElement("input");
        input.inputMode = kind === "int" ? "numeric" : "decimal";
        input.autocomplete = "off";
      }
      input.id = id;
      input.name = name;
      input.dataset.field = `model.${g.key}.${name}`;
      input.dataset.kind = kind || "num";
      row.append(l, input);
      fs.appendChild(row);
    }
    modelForm.appendChild(fs);
  }
  resetModel();
}

function enableGroup(g) {
  const on = $(`#m-${g.key}-on`).checked;
  for (const [name] of g.fields) $(`#m-${g.key}-${name}`).disabled = !on;
}

function resetModel() {
  for (const g of MODEL_GROUPS) {
    for (const [name, , , def] of g.fields) $(`#m-${g.key}-${name}`).value = inputText(def);
    if (g.optional) {
      $(`#m-${g.key}-on`).checked = false;
      enableGroup(g);
    }
  }
  clearErrors(modelForm);
}

/** Parses one input: `undefined` when empty, else the value, or an error string. */
function parseInput(input) {
  const raw = input.value.trim();
  if (raw === "") return { value: undefined };
  const kind = input.dataset.kind || "num";
  if (kind === "choice" || kind === "str") return { value: raw };
  const v = Number(raw);
  if (!Number.isFinite(v)) return { error: `must be a number, got "${raw}"` };
  if (kind === "int" && !Number.isInteger(v)) return { error: `must be a whole number, got ${raw}` };
  return { value: v };
}

/** The model object of the requests, or throws an ApiError naming the first bad input. */
function readModel() {
  const model = {};
  for (const g of MODEL_GROUPS) {
    if (g.optional && !$(`#m-${g.key}-on`).checked) continue;
    const part = {};
    for (const [name] of g.fields) {
      const input = $(`#m-${g.key}-${name}`);
      const p = parseInput(input);
      if (p.error) throw new ApiError(p.error, input.dataset.field);
      if (p.value !== undefined) part[name] = p.value;
    }
    model[g.key] = part;
  }
  return model;
}

function fillModel(json) {
  const m = json && typeof json === "object" && json.model && typeof json.model === "object" ? json.model : json;
  if (!m || typeof m !== "object" || Array.isArray(m)) throw new Error("the file must hold a JSON object (a model, or {\"model\": …})");
  const known = new Set(MODEL_GROUPS.map((g) => g.key));
  const unknown = Object.keys(m).filter((k) => !known.has(k));
  for (const g of MODEL_GROUPS) {
    const part = m[g.key];
    if (part && typeof part === "object") {
      const names = new Set(g.fields.map((f) => f[0]));
      for (const k of Object.keys(part)) if (!names.has(k)) unknown.push(`${g.key}.${k}`);
    }
  }
  if (unknown.length) throw new Error(`unknown model field(s): ${unknown.join(", ")}`);
  resetModel();
  for (const g of MODEL_GROUPS) {
    const part = m[g.key];
    if (g.optional) {
      $(`#m-${g.key}-on`).checked = !!part;
      enableGroup(g);
    }
    if (!part) continue;
    for (const [name] of g.fields) {
      if (part[name] !== undefined && part[name] !== null) $(`#m-${g.key}-${name}`).value = inputText(part[name]);
    }
  }
}

/** The length unit of the API's amplitudes [m] (MODEL.md §4, `Nondim`): δ0 = clearance/2
 *  when the clearance is positive, else (W/K_c)^(2/3), or 1 µm with no load either. */
function lengthScale(model) {
  const b = model.bearing || {};
  const r = model.rotor || {};
  const clearance = b.radial_clearance_m ?? 2e-6;
  if (clearance > 0) return clearance / 2;
  const w = r.load_n ?? (44 * 9.80665) / 2;
  const kc = b.contact_stiffness_n_per_m1_5 ?? 7.26e9;
  return w > 0 ? Math.pow(w / kc, 2 / 3) : 1e-6;
}

$("#model-reset").addEventListener("click", resetModel);
$("#model-save").addEventListener("click", () => {
  const st = $("#model-status");
  clearErrors(modelForm);
  try {
    Charts.download("model.json", JSON.stringify(readModel(), null, 2) + "\n", false, "application/json");
    setStatus(st, "Saved model.json.", "ok");
  } catch (e) {
    showError(st, e, [modelForm]);
  }
});
$("#model-load").addEventListener("change", async (ev) => {
  const st = $("#model-status");
  const f = ev.target.files[0];
  ev.target.value = "";
  if (!f) return;
  try {
    fillModel(JSON.parse(await f.text()));
    setStatus(st, `Loaded ${f.name}.`, "ok");
  } catch (e) {
    setStatus(st, `${f.name}: ${e.message}`, "error");
  }
});

// ---------------------------------------------------------------- view parameters

/** Reads a view form's `data-field` inputs into `out` (numbers parsed; empty omitted). */
function readParams(form, out = {}) {
  for (const input of $$("[data-field]", form)) {
    const name = input.dataset.field;
    if (name.startsWith("model.") || input.type === "file" || input.tagName === "TEXTAREA") continue;
    if (input.type === "checkbox") {
      out[name] = input.checked;
      continue;
    }
    if (input.tagName === "SELECT") {
      out[name] = input.value;
      continue;
    }
    const kind = name === "harmonics" || name === "samples" ? "int" : "num";
    input.dataset.kind = kind;
    const p = parseInput(input);
    if (p.error) throw new ApiError(p.error, name);
    if (p.value !== undefined) out[name] = p.value;
  }
  return out;
}

function rows(data) {
  return data.map((r) => r.map((v) => (v === null || v === undefined ? "" : String(v))).join(",")).join("\n") + "\n";
}

/** Download buttons under a view: CSV and JSON of its data, PNG of each of its charts. */
function downloads(view, csvName, getCsv, getJson) {
  const box = $(`.downloads[data-for="${view}"]`);
  const mk = (text, title, fn) => {
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = text;
    b.title = title;
    b.addEventListener("click", fn);
    box.appendChild(b);
  };
  const need = (x) => {
    if (x === null || x === undefined) throw new Error("nothing to download yet");
    return x;
  };
  const st = $(`#${view}-status`) || $(`#stiff-status`);
  const guard = (fn) => () => {
    try {
      fn();
    } catch (e) {
      setStatus(st, e.message, "error");
    }
  };
  mk("Data CSV", "The data of this view as CSV", guard(() => Charts.download(`${csvName}.csv`, need(getCsv()), false, "text/csv")));
  mk("Data JSON", "The API's answers as JSON", guard(() => Charts.download(`${csvName}.json`, JSON.stringify(need(getJson()), null, 2), false, "application/json")));
  mk("Charts PNG", "Every chart of this view as PNG", guard(() => {
    const hosts = $$(`#view-${view} .chart`).filter((h) => Charts.get(h));
    if (!hosts.length) throw new Error("no chart drawn yet");
    hosts.forEach((h) => Charts.download(`${csvName}-${h.id}.png`, Charts.png(Charts.get(h)), true));
  }));
}

// ---------------------------------------------------------------- run-up / run-down

const runup = {
  form: $("#runup-form"),
  chartHost: $("#runup-chart"),
  controller: null,
  points: [],
  summary: null,
  request: null,
  scale: 1e-6,
  timer: null,
  annotations: [],
};

function sweepSeries(passes, shown) {
  const series = [{ label: "Speed [rpm]", value: (u, v) => (v == null ? "–" : `${num(v, 5)} rpm`) }];
  const layout = [];
  for (const pass of passes) {
    for (let k = 1; k <= shown; k++) {
      for (const c of ["x", "y"]) {
        const color = Charts.PALETTE[(2 * (k - 1) + (c === "y" ? 1 : 0)) % Charts.PALETTE.length];
        series.push({
          label: `|${c.toUpperCase()}${k}| ${pass}`,
          stroke: color,
          width: 1.6,
          dash: pass === "down" ? [7, 4] : undefined,
          spanGaps: true,
          points: { show: false },
          value: (u, v) => (v == null ? "–" : `${num(v, 4)} µm`),
        });
        layout.push({ pass, c, k });
      }
    }
  }
  return { series, layout };
}

function shownHarmonics() {
  return Math.max(1, Math.min(8, parseInt($("#runup-shown").value, 10) || 2));
}

function drawSweep() {
  runup.timer = null;
  const shown = shownHarmonics();
  if (runup.summary) runup.annotations = sweepAnnotations(runup.summary, shown);
  const passes = runup.passes;
  const key = `${passes.join()}|${shown}`;
  let u = Charts.get(runup.chartHost);
  const speeds = Array.from(new Set(runup.points.map((p) => p.speed_rpm))).sort((a, b) => a - b);
  const index = new Map(speeds.map((s, i) => [s, i]));
  const { series, layout } = sweepSeries(passes, shown);
  const data = [speeds];
  const mu = runup.scale * 1e6;
  for (const { pass, c, k } of layout) {
    const col = new Array(speeds.length).fill(null);
    for (const p of runup.points) {
      if (p.direction !== pass) continue;
      const a = p.amplitude && p.amplitude[c] ? p.amplitude[c][k - 1] : null;
      if (a !== null && a !== undefined && Number.isFinite(a)) col[index.get(p.speed_rpm)] = a * mu;
    }
    data.push(col);
  }
  if (!u || u._key !== key) {
    u = Charts.create(
      runup.chartHost,
      {
        title: "Frequency–amplitude curves (up solid, down dashed)",
        height: 360,
        scales: { x: { time: false }, y: { range: (u, mn, mx) => [0, mx > 0 ? mx * 1.08 : 1] } },
        series,
        axes: [
          { label: "Shaft speed [rpm]" },
          { label: "Harmonic amplitude [µm]", size: 60 },
        ],
        legend: { live: true },
        hooks: { draw: [Charts.annotations(() => runup.annotations)] },
      },
      data
    );
    u._key = key;
  } else {
    u.setData(data);
  }
  // Points in the chart: one per (pass, speed) with a value in that pass's first series.
  let plotted = 0;
  layout.forEach((l, i) => {
    if (l.k === 1 && l.c === "x") plotted += data[i + 1].filter((v) => v !== null).length;
  });
  dash.pointsPlotted = plotted;
  dash.draws.push({ plotted, received: runup.points.length, open: dash.streamOpen });
}

function scheduleSweepDraw() {
  if (!runup.timer) runup.timer = setTimeout(drawSweep, 40);
}

function expectedPoints(req) {
  const n = Math.floor((req.to_rpm - req.from_rpm) / req.step_rpm + 1e-9) + 1;
  const grid = Math.abs(req.from_rpm + (n - 1) * req.step_rpm - req.to_rpm) > 1e-9 * req.to_rpm ? n + 1 : n;
  return req.direction === "up_down" ? 2 * grid : grid;
}

function showProgress(final) {
  const n = runup.points.length;
  const total = final ? n : runup.expected;
  const prog = $("#runup-progress");
  prog.max = Math.max(1, total);
  prog.value = Math.min(n, prog.max);
  const last = runup.points[n - 1];
  const at = last ? `, at ${num(last.speed_rpm, 5)} rpm (${last.direction})` : "";
  $("#runup-count").textContent = `${n} / ${total} points${at}`;
}

function sweepAnnotations(s, shown) {
  const mu = runup.scale * 1e6;
  const a = [];
  const lo = runup.request.from_rpm;
  const hi = runup.request.to_rpm;
  const colorOf = (dir, k) => Charts.PALETTE[(2 * (k - 1) + (dir === "y" ? 1 : 0)) % Charts.PALETTE.length];
  for (const e of s.linear_estimates) {
    const color = colorOf(e.direction, 1);
    if (e.primary_rpm >= lo && e.primary_rpm <= hi)
      a.push({ kind: "vline", x: e.primary_rpm, color, dash: [2, 4], label: `lin. ${e.direction} 1×` });
    e.superharmonic_rpm.forEach((r, i) => {
      if (i + 2 <= shown && r >= lo && r <= hi) a.push({ kind: "vline", x: r, color: colorOf(e.direction, i + 2), dash: [2, 4], label: `lin. ${e.direction} ${i + 2}×` });
    });
  }
  for (const f of s.folds) a.push({ kind: "vline", x: f.speed_rpm, color: "#777", dash: [6, 2, 1, 2] });
  for (const j of s.jumps)
    a.push({ kind: "arrow", x: j.to_rpm, y0: j.amplitude_before * mu, y1: j.amplitude_after * mu, color: "#333" });
  for (const r of s.resonances)
    if (r.harmonic <= shown)
      a.push({ kind: "point", x: r.speed_rpm, y: r.amplitude * mu, color: colorOf(r.direction, r.harmonic), label: `${r.direction.toUpperCase()}${r.harmonic}` });
  return a;
}

function sweepSide(s) {
  const mu = runup.scale * 1e6;
  const side = $("#runup-side");
  const tr = (cells, th) => `<tr>${cells.map((c) => (th ? `<th>${c}</th>` : `<td>${c}</td>`)).join("")}</tr>`;
  let h = `<h3>Resonances (${s.resonances.length})</h3><p class="hint">↑ up pass, ↓ down pass; fold: the peak is a branch end; Δ: peak vs the linearised (E20) speed of the mode in brackets when it is not the peak's direction.</p>`;
  if (s.resonances.length) {
    h += "<table>" + tr(["pass", "dir·k", "peak [rpm]", "amp. [µm]", "E20 [rpm]", "Δ"], true);
    for (const r of s.resonances)
      h += tr([
        (r.pass === "up" ? "↑" : "↓") + (r.at_fold ? " fold" : ""),
        `${r.direction}·${r.harmonic}`,
        num(r.speed_rpm, 5),
        num(r.amplitude * mu, 3),
        num(r.linear_rpm, 5) + (r.mode === r.direction ? "" : ` (${r.mode})`),
        `${num((100 * (r.speed_rpm - r.linear_rpm)) / r.linear_rpm, 2)}%`,
      ]);
    h += "</table>";
  } else h += `<p class="hint">No peak inside the range.</p>`;
  h += `<h3>Linearised (E17–E20)</h3><table>` + tr(["dir", "k̄ [N/m]", "f_n [Hz]", "1× [rpm]", "2×, 3×, 4× [rpm]"], true);
  for (const e of s.linear_estimates)
    h += tr([e.direction, num(e.mean_stiffness_n_per_m, 4), num(e.natural_hz, 4), num(e.primary_rpm, 5), e.superharmonic_rpm.map((v) => num(v, 4)).join(", ")]);
  h += "</table>";
  h += `<h3>Folds (${s.folds.length}), jumps (${s.jumps.length})</h3>`;
  if (s.folds.length) h += `<p>Folds: ${s.folds.map((f) => `${num(f.speed_rpm, 5)} rpm (${f.direction})`).join(", ")}</p>`;
  if (s.jumps.length)
    h += `<p>Jumps: ${s.jumps.map((j) => `${j.direction} ${num(j.from_rpm, 5)} → ${num(j.to_rpm, 5)} rpm, ${num(j.amplitude_before * mu, 3)} → ${num(j.amplitude_after * mu, 3)} µm`).join("; ")}</p>`;
  h += `<p class="hint">${s.points} points, ${s.failed_points} without a converged orbit, ${s.continuation_steps} continuation steps.</p>`;
  side.innerHTML = h;
}

async function runSweep(ev) {
  ev.preventDefault();
  const st = $("#runup-status");
  clearErrors(runup.form, modelForm);
  if (runup.controller) return;
  let req;
  try {
    req = readParams(runup.form, { model: readModel() });
  } catch (e) {
    showError(st, e, [runup.form, modelForm]);
    return;
  }
  runup.request = req;
  runup.scale = lengthScale(req.model);
  runup.points = [];
  runup.summary = null;
  runup.annotations = [];
  runup.passes = req.direction === "up" ? ["up"] : req.direction === "down" ? ["down"] : ["up", "down"];
  runup.expected = Number.isFinite(req.from_rpm + req.to_rpm + req.step_rpm) && req.step_rpm > 0 ? expectedPoints(req) : 0;
  Charts.destroy(runup.chartHost);
  dash.pointsReceived = 0;
  dash.pointsPlotted = 0;
  dash.summary = null;
  dash.draws = [];
  dash.sweepDone = false;
  dash.sweepRuns += 1;
  const ctl = (runup.controller = new AbortController());
  $("#runup-run").disabled = true;
  $("#runup-stop").disabled = false;
  setStatus(st, "Sweeping…");
  showProgress(false);
  $("#runup-side").innerHTML = `<h3>Resonances</h3><p class="hint">Marked when the sweep's summary arrives.</p>`;
  let stopped = false;
  let streamError = null;
  try {
    let res;
    try {
      res = await fetch(apiBase() + "/v1/sweep", {
        method: "POST",
        headers: { "content-type": "application/json", accept: "application/x-ndjson" },
        body: JSON.stringify(req),
        signal: ctl.signal,
      });
    } catch (e) {
      if (e.name === "AbortError") throw e;
      throw networkError(e);
    }
    if (!res.ok) throw await errorOf(res);
    dash.streamOpen = true;
    const reader = res.body.getReader();
    const decoder = new TextDecoder();
    let buf = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      buf += decoder.decode(value, { stream: true });
      let nl;
      while ((nl = buf.indexOf("\n")) >= 0) {
        const line = buf.slice(0, nl).trim();
        buf = buf.slice(nl + 1);
        if (!line) continue;
        const obj = JSON.parse(line);
        if (obj.summary) {
          runup.summary = obj.summary;
        } else if (obj.error) {
          streamError = new ApiError(obj.error.message, obj.error.field, null, obj.error.code);
        } else {
          runup.points.push(obj);
          dash.pointsReceived = runup.points.length;
          scheduleSweepDraw();
          showProgress(false);
        }
      }
    }
  } catch (e) {
    if (e.name === "AbortError") stopped = true;
    else streamError = e;
  } finally {
    if (runup.timer) clearTimeout(runup.timer);
    if (runup.points.length) drawSweep();
    dash.streamOpen = false;
    runup.controller = null;
    $("#runup-run").disabled = false;
    $("#runup-stop").disabled = true;
  }
  if (runup.summary) {
    const s = runup.summary;
    dash.summary = s;
    runup.annotations = sweepAnnotations(s, shownHarmonics());
    sweepSide(s);
    const u = Charts.get(runup.chartHost);
    if (u) u.redraw(false);
    showProgress(true);
    setStatus(st, `Done: ${s.points} points, ${s.resonances.length} resonances, ${s.folds.length} folds, ${s.jumps.length} jumps.`, "ok");
  } else if (stopped) {
    showProgress(false);
    $("#runup-side").innerHTML = `<h3>Resonances</h3><p class="hint">The sweep was stopped, so there is no summary (peaks, folds, jumps, linear estimates): run it to the end.</p>`;
    setStatus(st, `Stopped after ${runup.points.length} points: the stream was dropped, so the server stopped the sweep.`, "ok");
  } else if (streamError) {
    showError(st, streamError, [runup.form, modelForm]);
    if (!runup.points.length) Charts.message(runup.chartHost, `No curve: ${streamError.message}`, true);
  } else {
    setStatus(st, `The stream ended without a summary after ${runup.points.length} points.`, "error");
  }
  dash.sweepDone = true;
}

runup.form.addEventListener("submit", runSweep);
$("#runup-stop").addEventListener("click", () => runup.controller && runup.controller.abort());
$("#runup-shown").addEventListener("change", () => runup.points.length && drawSweep());
Charts.message(runup.chartHost, "Run a sweep: the curves grow point by point as the server streams them.");
downloads(
  "runup",
  "sweep",
  () => {
    if (!runup.points.length) return null;
    const k = Math.max(...runup.points.map((p) => p.amplitude.x.length));
    const head = ["speed_rpm", "direction", "converged", "stable", "branch", "max_floquet_multiplier"];
    for (const c of ["x", "y"]) for (let i = 1; i <= k; i++) head.push(`${c}${i}_um`);
    const mu = runup.scale * 1e6;
    return rows([
      head,
      ...runup.points.map((p) => [
        p.speed_rpm, p.direction, p.converged, p.stable, p.branch, p.max_floquet_multiplier,
        ...["x", "y"].flatMap((c) => Array.from({ length: k }, (_, i) => (p.amplitude[c][i] ?? null) === null ? null : p.amplitude[c][i] * mu)),
      ]),
    ]);
  },
  () => (runup.points.length ? { request: runup.request, points: runup.points, summary: runup.summary } : null)
);

// ---------------------------------------------------------------- steady state at one speed

const steady = { form: $("#steady-form"), solve: null, spectrum: null, request: null };

/** X(θ) = mean + Σ_k cos_k cos kθ + sin_k sin kθ of one direction's coefficients. */
function series(s, theta) {
  let v = s.mean;
  for (let k = 1; k <= s.cos.length; k++) v += s.cos[k - 1] * Math.cos(k * theta) + s.sin[k - 1] * Math.sin(k * theta);
  return v;
}

function drawSteady() {
  const r = steady.solve;
  const mu = r.length_scale_m * 1e6;
  const n = 361;
  const ox = [];
  const oy = [];
  for (let i = 0; i < n; i++) {
    const th = (2 * Math.PI * i) / (n - 1);
    ox.push(series(r.coefficients.x, th) * mu);
    oy.push(series(r.coefficients.y, th) * mu);
  }
  const clearanceUm = (steady.request.model.bearing.radial_clearance_m ?? 2e-6) * 0.5e6;
  const u = Charts.create(
    $("#steady-orbit"),
    {
      title: `Orbit at ${num(r.speed_rpm, 5)} rpm`,
      mode: 2,
      height: 330,
      square: true,
      scales: { x: { time: false, auto: false }, y: { auto: false } },
      series: [{}, { label: "orbit (one period)", stroke: "#1f5fbf", width: 2, points: { show: false }, paths: uPlot.paths.linear(), facets: [{ scale: "x", auto: false }, { scale: "y", auto: false }] }],
      axes: [{ label: "x [µm]" }, { label: "y [µm] (gravity −y)", size: 56 }],
      legend: { show: true, live: false },
      cursor: { show: false },
      hooks: { draw: [Charts.circle(() => clearanceUm)] },
    },
    [null, [ox, oy]]
  );
  const lo = (a) => Math.min(...a);
  const hi = (a) => Math.max(...a);
  const rc = clearanceUm > 0 ? clearanceUm : 0;
  const pad = 0.08 * Math.max(hi(ox) - lo(ox), hi(oy) - lo(oy), 2 * rc, 1e-6);
  Charts.equalAspect(u, Math.min(lo(ox), -rc) - pad, Math.max(hi(ox), rc) + pad, Math.min(lo(oy), -rc) - pad, Math.max(hi(oy), rc) + pad);

  // x(t), y(t) over two periods.
  const period = 1 / r.fundamental_hz;
  const m = 400;
  const t = [];
  const xt = [];
  const yt = [];
  for (let i = 0; i <= m; i++) {
    const ti = (2 * period * i) / m;
    const th = 2 * Math.PI * r.fundamental_hz * ti;
    t.push(ti * 1e3);
    xt.push(series(r.coefficients.x, th) * mu);
    yt.push(series(r.coefficients.y, th) * mu);
  }
  Charts.create(
    $("#steady-time"),
    {
      title: "x(t), y(t) over two periods",
      height: 260,
      scales: { x: { time: false } },
      series: [
        { label: "t", value: (u, v) => (v == null ? "–" : `${num(v, 4)} ms`) },
        { label: "x(t)", stroke: "#1f5fbf", width: 1.6, value: (u, v) => `${num(v, 4)} µm` },
        { label: "y(t)", stroke: "#d1372c", width: 1.6, value: (u, v) => `${num(v, 4)} µm` },
      ],
      axes: [{ label: "Time [ms]" }, { label: "Displacement [µm]", size: 56 }],
    },
    [t, xt, yt]
  );

  // The line spectrum (amplitudes of the harmonics of VC), labelled.
  const sp = steady.spectrum;
  const smu = sp.units === "delta0" ? mu : 1;
  const f = sp.frequency_hz;
  const sx = sp.x.map((v) => v * smu);
  const sy = sp.y.map((v) => v * smu);
  const labels = [];
  const seen = new Set();
  for (const p of sp.peaks) {
    if (!p.label || seen.has(p.label)) continue;
    seen.add(p.label);
    const i = f.indexOf(p.frequency_hz);
    const top = i >= 0 ? Math.max(sx[i], sy[i]) : p.amplitude * smu;
    labels.push({ kind: "text", x: p.frequency_hz, y: top, color: "#222", label: p.label });
  }
  const bars = uPlot.paths.bars;
  Charts.create(
    $("#steady-spectrum"),
    {
      title: "Line spectrum (harmonics of VC = BPFO)",
      height: 330,
      scales: { x: { time: false, range: (u, mn, mx) => [0, mx + r.fundamental_hz * 0.7] }, y: { range: (u, mn, mx) => [0, mx * 1.18 || 1] } },
      series: [
        { label: "f", value: (u, v) => (v == null ? "–" : `${num(v, 5)} Hz`) },
        { label: "|X|", stroke: "#1f5fbf", fill: "#1f5fbf99", paths: bars({ size: [0.3, 14], align: -1 }), points: { show: false }, value: (u, v) => `${num(v, 4)} µm` },
        { label: "|Y|", stroke: "#d1372c", fill: "#d1372c99", paths: bars({ size: [0.3, 14], align: 1 }), points: { show: false }, value: (u, v) => `${num(v, 4)} µm` },
      ],
      axes: [{ label: "Frequency [Hz]" }, { label: "Amplitude [µm]", size: 56 }],
      hooks: { draw: [Charts.annotations(() => labels)] },
    },
    [f, sx, sy]
  );
  dash.steady = {
    orbitPoints: ox.filter(Number.isFinite).length,
    orbitRangeUm: { x: [lo(ox), hi(ox)], y: [lo(oy), hi(oy)] },
    timePoints: t.length,
    spectrumLines: sx.filter((v) => v > 0).length + sy.filter((v) => v > 0).length,
    labels: labels.map((l) => l.label),
  };
}

function steadyInfo() {
  const r = steady.solve;
  const fq = r.frequencies;
  const te = r.truncation_estimate;
  const row = (k, v, cls) => `<dt>${k}</dt><dd${cls ? ` class="${cls}"` : ""}>${v}</dd>`;
  let h = `<h3>Solution at ${num(r.speed_rpm, 5)} rpm</h3><dl class="kv">`;
  h += row("converged", `${r.converged ? "yes" : "no"} (${r.termination})`, r.converged ? "" : "warn");
  h += row("method, route", `${r.method}, ${r.route}; warm start ${r.warm_start}`);
  h += row("iterations", `${r.iterations} (route total ${r.total_iterations})`);
  h += row("residual", num(r.residual_norm, 3));
  h += row("harmonics K", r.harmonics);
  h += row("truncation estimate", te === undefined || te === null ? "–" : `${num(te, 3)} δ₀ = ${withUnit(te * r.length_scale_m * 1e6, "µm", 3)}${te > 1e-2 ? " (above 1e-2: raise K)" : ""}`, te > 1e-2 ? "warn" : "");
  if (r.stability) {
    const s = r.stability;
    h += row("stability", `${s.stable ? "stable" : "unstable"}, max |μ| = ${num(s.max_floquet_multiplier, 5)}`, s.stable ? "" : "warn");
  } else h += row("stability", "not computed");
  h += row("length unit δ₀", withUnit(r.length_scale_m * 1e6, "µm"));
  h += row("VC = BPFO", withUnit(fq.vc_hz, "Hz", 5));
  h += row("shaft 1X", withUnit(fq.shaft_hz, "Hz", 5));
  h += row("cage FTF", withUnit(fq.cage_hz, "Hz", 5));
  h += row("BPFI", withUnit(fq.bpfi_hz, "Hz", 5));
  h += row("BSF", withUnit(fq.bsf_hz, "Hz", 5));
  h += row("mean x, y", `${withUnit(r.coefficients.x.mean * r.length_scale_m * 1e6, "µm")}, ${withUnit(r.coefficients.y.mean * r.length_scale_m * 1e6, "µm")}`);
  h += "</dl>";
  if (r.stability && r.stability.multipliers.length) {
    h += `<p class="hint">Floquet multipliers (largest first): ${r.stability.multipliers.slice(0, 4).map(([re, im]) => `${num(re, 3)}${im >= 0 ? "+" : "−"}${num(Math.abs(im), 3)}i`).join(", ")}…</p>`;
  }
  $("#steady-info").innerHTML = h;
}

async function runSteady(ev) {
  ev.preventDefault();
  const st = $("#steady-status");
  clearErrors(steady.form, modelForm);
  let req;
  try {
    req = readParams(steady.form, { model: readModel() });
  } catch (e) {
    showError(st, e, [steady.form, modelForm]);
    return;
  }
  req.stability = $('[name="stability"]', steady.form).checked;
  req.model.bearing = req.model.bearing || {};
  steady.request = req;
  dash.steady = null;
  setStatus(st, "Solving…");
  $("#steady-run").disabled = true;
  try {
    const specReq = { model: req.model, speed_rpm: req.speed_rpm };
    if (req.harmonics !== undefined) specReq.harmonics = req.harmonics;
    if (req.samples !== undefined) specReq.samples = req.samples;
    const [solve, spectrum] = await Promise.all([post("/v1/solve", req), post("/v1/spectrum", specReq)]);
    steady.solve = solve;
    steady.spectrum = spectrum;
    drawSteady();
    steadyInfo();
    setStatus(st, solve.converged ? `Converged in ${solve.iterations} iterations.` : `Not converged (${solve.termination}): the curves show the last iterate.`, solve.converged ? "ok" : "error");
  } catch (e) {
    showError(st, e, [steady.form, modelForm]);
    steady.solve = steady.spectrum = null;
    for (const id of ["#steady-orbit", "#steady-time", "#steady-spectrum"]) Charts.message($(id), `No result: ${e.message}`, true);
    $("#steady-info").innerHTML = `<h3>Solution</h3><p class="status error">No result: ${e.field ? e.field + ": " : ""}${e.message.replace(/</g, "&lt;")}</p>`;
  } finally {
    $("#steady-run").disabled = false;
  }
}
steady.form.addEventListener("submit", runSteady);
for (const [id, text] of [["#steady-orbit", "Solve a speed to see the orbit with the clearance circle."], ["#steady-time", "x(t) and y(t) appear here."], ["#steady-spectrum", "The labelled line spectrum appears here."]])
  Charts.message($(id), text);
downloads(
  "steady",
  "steady-state",
  () => {
    if (!steady.solve) return null;
    const r = steady.solve;
    const mu = r.length_scale_m * 1e6;
    const out = [["theta_rad", "t_s", "x_um", "y_um"]];
    for (let i = 0; i <= 360; i++) {
      const th = (2 * Math.PI * i) / 360;
      out.push([th, th / (2 * Math.PI * r.fundamental_hz), series(r.coefficients.x, th) * mu, series(r.coefficients.y, th) * mu]);
    }
    return rows(out);
  },
  () => (steady.solve ? { request: steady.request, solve: steady.solve, spectrum: steady.spectrum } : null)
);

// ---------------------------------------------------------------- healthy vs defective

const compare = { form: $("#compare-form"), result: null, request: null };

function drawCompare() {
  const r = compare.result;
  const cats = [];
  const healthy = [];
  const defective = [];
  const labels = [];
  for (const d of ["x", "y"]) {
    for (const which of ["basic", "second"]) {
      const h = r[d][which];
      if (!h) continue;
      cats.push(`${d}: ${h.label}`);
      const i = cats.length;
      healthy.push(h.healthy_m * 1e6);
      defective.push(h.defective_m * 1e6);
      labels.push({ kind: "text", x: i, y: Math.max(h.healthy_m, h.defective_m) * 1e6, color: "#222", label: h.ratio === null ? "ratio –" : `×${num(h.ratio, 3)}` });
    }
  }
  const xs = cats.map((_, i) => i + 1);
  const bars = uPlot.paths.bars;
  Charts.create(
    $("#compare-chart"),
    {
      title: `Healthy vs defective at ${num(r.speed_rpm, 5)} rpm (VC = ${num(r.fundamental_hz, 5)} Hz)`,
      height: 380,
      scales: { x: { time: false, range: [0.4, cats.length + 0.6] }, y: { range: (u, mn, mx) => [0, mx * 1.15 || 1] } },
      series: [
        { label: "indicator", value: (u, v) => (v == null ? "–" : cats[Math.round(v) - 1] || "") },
        { label: "healthy", stroke: "#2a9d3f", fill: "#2a9d3faa", paths: bars({ size: [0.35], align: -1 }), points: { show: false }, value: (u, v) => `${num(v, 4)} µm` },
        { label: "defective", stroke: "#d1372c", fill: "#d1372caa", paths: bars({ size: [0.35], align: 1 }), points: { show: false }, value: (u, v) => `${num(v, 4)} µm` },
      ],
      axes: [
        { label: "Direction and harmonic", splits: () => xs, values: (u, splits) => splits.map((v) => cats[v - 1] || "") },
        { label: "Amplitude [µm]", size: 60 },
      ],
      hooks: { draw: [Charts.annotations(() => labels)] },
    },
    [xs, healthy, defective]
  );
  const tr = (cells, th) => `<tr>${cells.map((c) => (th ? `<th>${c}</th>` : `<td>${c}</td>`)).join("")}</tr>`;
  let h = `<h3>Every harmonic</h3><p class="hint">${r.converged ? "Both solves converged." : "A solve did not converge."} 2VC/2BPFO is the indicator that tells a defect.</p>`;
  for (const d of ["x", "y"]) {
    h += `<table><caption>${d.toUpperCase()}</caption>` + tr(["label", "f [Hz]", "healthy [µm]", "defective [µm]", "ratio"], true);
    for (const c of r[d].harmonics) h += tr([c.label, num(c.frequency_hz, 5), num(c.healthy_m * 1e6, 4), num(c.defective_m * 1e6, 4), c.ratio === null ? "–" : num(c.ratio, 4)]);
    h += "</table>";
  }
  $("#compare-side").innerHTML = h;
}

compare.form.addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const st = $("#compare-status");
  clearErrors(compare.form, modelForm);
  let req;
  try {
    req = readParams(compare.form, { model: readModel() });
  } catch (e) {
    showError(st, e, [compare.form, modelForm]);
    return;
  }
  compare.request = req;
  setStatus(st, "Comparing…");
  $("#compare-run").disabled = true;
  try {
    compare.result = await post("/v1/compare", req);
    drawCompare();
    setStatus(st, `Compared at ${num(compare.result.speed_rpm, 5)} rpm.`, "ok");
  } catch (e) {
    showError(st, e, [compare.form, modelForm]);
    compare.result = null;
    $("#compare-side").innerHTML = "";
    Charts.message($("#compare-chart"), `No comparison: ${e.message}`, true);
  } finally {
    $("#compare-run").disabled = false;
  }
});
Charts.message($("#compare-chart"), "Compare a healthy and a defective bearing at one speed: bars at VC/BPFO and 2VC/2BPFO with their ratios.");
downloads(
  "compare",
  "compare",
  () => {
    const r = compare.result;
    if (!r) return null;
    const out = [["direction", "harmonic", "label", "frequency_hz", "healthy_m", "defective_m", "ratio"]];
    for (const d of ["x", "y"]) for (const c of r[d].harmonics) out.push([d, c.harmonic, c.label, c.frequency_hz, c.healthy_m, c.defective_m, c.ratio]);
    return rows(out);
  },
  () => (compare.result ? { request: compare.request, response: compare.result } : null)
);

// ---------------------------------------------------------------- measured signal

const signal = { form: $("#signal-form"), data: null, result: null, request: null, name: null };

/** Numeric rows of a CSV/TSV/whitespace table; a non-numeric first line is the header. */
function parseTable(text) {
  const lines = text.split(/\r?\n/).map((l) => l.trim()).filter((l) => l && !l.startsWith("#"));
  if (!lines.length) throw new Error("no data lines");
  const split = (l) => l.split(/[,;\t ]+/).filter((c) => c !== "");
  let header = null;
  if (split(lines[0]).some((c) => !Number.isFinite(Number(c)))) header = split(lines.shift()).map((h) => h.toLowerCase());
  const table = lines.map((l, i) => {
    const cells = split(l).map(Number);
    const bad = cells.findIndex((v) => !Number.isFinite(v));
    if (bad >= 0) throw new Error(`line ${i + (header ? 2 : 1)}: column ${bad + 1} is not a number`);
    return cells;
  });
  const width = table[0].length;
  const ragged = table.findIndex((r) => r.length !== width);
  if (ragged >= 0) throw new Error(`line ${ragged + (header ? 2 : 1)} has ${table[ragged].length} columns, the first ${width}`);
  return { header, columns: Array.from({ length: width }, (_, j) => table.map((r) => r[j])) };
}

function signalFromTable(t) {
  const cols = t.columns;
  const hasTime = t.header ? /^(t|time)/.test(t.header[0]) : cols.length === 3;
  let rate = null;
  let x;
  let y;
  if (hasTime) {
    const tt = cols[0];
    if (tt.length < 2 || !(tt[tt.length - 1] > tt[0])) throw new Error("the time column must increase");
    rate = (tt.length - 1) / (tt[tt.length - 1] - tt[0]);
    x = cols[1];
    y = cols[2];
  } else {
    x = cols[0];
    y = cols[1];
  }
  if (!x) throw new Error("no signal column");
  return { rate, x, y: y || x.map(() => 0), units: "input units" };
}

$("#signal-file").addEventListener("change", async (ev) => {
  const st = $("#signal-status");
  const f = ev.target.files[0];
  if (!f) return;
  try {
    signal.data = signalFromTable(parseTable(await f.text()));
    signal.name = f.name;
    if (signal.data.rate) $('[name="sample_rate_hz"]', signal.form).value = num(signal.data.rate, 10);
    drawSignalTime();
    setStatus(st, `${f.name}: ${signal.data.x.length} samples${signal.data.rate ? ` at ${num(signal.data.rate, 6)} Hz (from the time column)` : ""}.`, "ok");
  } catch (e) {
    signal.data = null;
    setStatus(st, `${f.name}: ${e.message}`, "error");
    Charts.message($("#signal-time"), `Cannot read ${f.name}: ${e.message}`, true);
  }
});

$("#signal-simulate").addEventListener("click", async () => {
  const st = $("#signal-status");
  clearErrors(signal.form, modelForm);
  let req;
  try {
    const p = readParams(signal.form);
    req = { model: readModel(), speed_rpm: p.speed_rpm, sample_rate_hz: p["signal.sample_rate_hz"] || 16384, duration_s: 0.25 };
  } catch (e) {
    showError(st, e, [signal.form, modelForm]);
    return;
  }
  setStatus(st, "Simulating…");
  try {
    const r = await post("/v1/simulate", req);
    signal.data = { rate: r.sample_rate_hz, x: r.x_m.map((v) => v * 1e6), y: r.y_m.map((v) => v * 1e6), units: "µm" };
    signal.name = "simulated";
    $('[name="sample_rate_hz"]', signal.form).value = num(r.sample_rate_hz, 10);
    drawSignalTime();
    setStatus(st, `Simulated ${r.x_m.length} samples at ${num(r.sample_rate_hz, 6)} Hz (RK, /v1/simulate); press Spectrum.`, "ok");
  } catch (e) {
    showError(st, e, [signal.form, modelForm]);
  }
});

function drawSignalTime() {
  const d = signal.data;
  const rate = d.rate || Number($('[name="sample_rate_hz"]', signal.form).value) || 1;
  const n = Math.min(d.x.length, 4096);
  const t = Array.from({ length: n }, (_, i) => (i / rate) * 1e3);
  Charts.create(
    $("#signal-time"),
    {
      title: `Signal (${n < d.x.length ? `first ${n} of ` : ""}${d.x.length} samples)`,
      height: 280,
      scales: { x: { time: false } },
      series: [{ label: "t", value: (u, v) => (v == null ? "–" : `${num(v, 4)} ms`) }, { label: "x", stroke: "#1f5fbf", width: 1.2 }, { label: "y", stroke: "#d1372c", width: 1.2 }],
      axes: [{ label: "Time [ms]" }, { label: `Signal [${d.units}]`, size: 60 }],
    },
    [t, d.x.slice(0, n), d.y.slice(0, n)]
  );
}

signal.form.addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const st = $("#signal-status");
  clearErrors(signal.form, modelForm);
  if (!signal.data) {
    setStatus(st, "Choose a CSV file (or a simulated signal) first.", "error");
    Charts.message($("#signal-spectrum"), "No signal yet.", true);
    return;
  }
  let req;
  try {
    const p = readParams(signal.form);
    const rate = p["signal.sample_rate_hz"] ?? signal.data.rate;
    if (rate === undefined || rate === null) throw new ApiError("give the sample rate (the file has no time column)", "signal.sample_rate_hz");
    req = { model: readModel(), speed_rpm: p.speed_rpm, window: p.window, signal: { sample_rate_hz: rate, x: signal.data.x, y: signal.data.y } };
  } catch (e) {
    showError(st, e, [signal.form, modelForm]);
    return;
  }
  signal.request = req;
  setStatus(st, "Computing the spectrum…");
  try {
    const r = (signal.result = await post("/v1/spectrum", req));
    const labels = [];
    const seen = new Set();
    for (const p of r.peaks) {
      if (!p.label || seen.has(p.label)) continue;
      seen.add(p.label);
      labels.push({ kind: "point", x: p.frequency_hz, y: p.amplitude, color: p.direction === "x" ? "#1f5fbf" : "#d1372c", label: p.label });
    }
    const fmax = Math.min(r.frequency_hz[r.frequency_hz.length - 1], 6 * r.frequencies.bpfi_hz);
    const units = signal.data.units;
    Charts.create(
      $("#signal-spectrum"),
      {
        title: `Amplitude spectrum (${req.window}, Δf = ${num(r.resolution_hz, 3)} Hz)`,
        height: 280,
        scales: { x: { time: false, range: [0, fmax] }, y: { range: (u, mn, mx) => [0, mx * 1.18 || 1] } },
        series: [
          { label: "f", value: (u, v) => (v == null ? "–" : `${num(v, 5)} Hz`) },
          { label: "|X(f)|", stroke: "#1f5fbf", width: 1.2, points: { show: false } },
          { label: "|Y(f)|", stroke: "#d1372c", width: 1.2, points: { show: false } },
        ],
        axes: [{ label: "Frequency [Hz]" }, { label: `Amplitude [${units}]`, size: 60 }],
        hooks: { draw: [Charts.annotations(() => labels)] },
      },
      [r.frequency_hz, r.x, r.y]
    );
    const tr = (cells, th) => `<tr>${cells.map((c) => (th ? `<th>${c}</th>` : `<td>${c}</td>`)).join("")}</tr>`;
    let h = "<table>" + tr(["label", "dir", "f [Hz]", `amplitude [${units}]`], true);
    for (const p of r.peaks) h += tr([p.label || "–", p.direction, num(p.frequency_hz, 5), num(p.amplitude, 4)]);
    $("#signal-peaks").innerHTML = h + "</table>";
    setStatus(st, `${r.peaks.length} peaks; VC = BPFO = ${num(r.frequencies.vc_hz, 5)} Hz at ${num(req.speed_rpm, 5)} rpm.`, "ok");
  } catch (e) {
    showError(st, e, [signal.form, modelForm]);
    signal.result = null;
    $("#signal-peaks").innerHTML = "";
    Charts.message($("#signal-spectrum"), `No spectrum: ${e.message}`, true);
  }
});
Charts.message($("#signal-time"), "Upload a CSV of a measured signal, or take a simulated one.");
Charts.message($("#signal-spectrum"), "Its labelled spectrum appears here.");
downloads(
  "signal",
  "signal-spectrum",
  () => {
    const r = signal.result;
    if (!r) return null;
    return rows([["frequency_hz", "x", "y"], ...r.frequency_hz.map((f, i) => [f, r.x[i], r.y[i]])]);
  },
  () => (signal.result ? { source: signal.name, response: signal.result } : null)
);

// ---------------------------------------------------------------- identification

const ident = { stiff: null, damp: null, stiffReq: null, dampReq: null, decay: null };

async function fileInto(input, textarea) {
  const f = input.files[0];
  if (f) textarea.value = await f.text();
}
$("#stiff-file").addEventListener("change", (e) => fileInto(e.target, $('[name="measurements"]')));
$("#damp-file").addEventListener("change", (e) => fileInto(e.target, $('[name="decay"]')));
$("#damp-example").addEventListener("click", () => {
  // A free decay of a 22 kg mass with c = 200 N·s/m at 150 Hz, 10 µm initial amplitude.
  const m = 22;
  const c = 200;
  const fd = 150;
  const sigma = c / (2 * m);
  const rate = 16384;
  const out = ["time_s,displacement_m"];
  for (let i = 0; i < rate / 2; i++) {
    const t = i / rate;
    out.push(`${t.toFixed(8)},${(1e-5 * Math.exp(-sigma * t) * Math.cos(2 * Math.PI * fd * t)).toExponential(6)}`);
  }
  $('[name="decay"]').value = out.join("\n");
});

$("#stiff-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const form = ev.target;
  const st = $("#stiff-status");
  clearErrors(form);
  let req;
  try {
    const ta = $('[name="measurements"]', form);
    let t;
    try {
      t = parseTable(ta.value);
    } catch (e) {
      throw new ApiError(e.message, "measurements");
    }
    if (t.columns.length < 2) throw new ApiError("needs two columns: load [N], displacement [m]", "measurements");
    req = { measurements: t.columns[0].map((l, i) => ({ load_n: l, displacement_m: t.columns[1][i] })) };
    for (const name of ["radial_clearance_m", "rotor_weight_n"]) {
      const input = $(`[name="${name}"]`, form);
      const p = parseInput(input);
      if (p.error) throw new ApiError(p.error, name);
      if (p.value !== undefined) req[name] = p.value;
    }
    req.fit_clearance = $('[name="fit_clearance"]', form).checked;
  } catch (e) {
    showError(st, e, [form]);
    return;
  }
  ident.stiffReq = req;
  setStatus(st, "Fitting…");
  try {
    const r = (ident.stiff = await post("/v1/stiffness/fit", req));
    const kv = (k, v) => `<dt>${k}</dt><dd>${v}</dd>`;
    let h = '<dl class="kv">';
    h += kv("K_c", `${withUnit(r.contact_stiffness_n_per_m1_5, "N/m^1.5", 5)}`);
    h += kv("95 % interval", `[${num(r.ci95[0], 5)}, ${num(r.ci95[1], 5)}] N/m^1.5`);
    h += kv("clearance 2δ₀", `${withUnit(r.radial_clearance_m * 1e6, "µm", 4)}${r.clearance_ci95 ? ` [${num(r.clearance_ci95[0] * 1e6, 4)}, ${num(r.clearance_ci95[1] * 1e6, 4)}] µm` : " (given)"}`);
    h += kv("RMS residual", withUnit(r.rms_residual_n, "N", 3));
    h += kv("radial stiffness (E22)", `${withUnit(r.radial_stiffness_n_per_m, "N/m", 4)} at ${withUnit(r.radial_stiffness_load_n, "N", 4)}`);
    h += kv("points", r.points);
    $("#stiff-result").innerHTML = h + "</dl>";
    const loads = req.measurements.map((m) => m.load_n);
    const disp = req.measurements.map((m) => m.displacement_m * 1e6);
    // The residual is K_c·g(δ) − (F + W)/2 per bearing, so the fitted applied load at each
    // measured displacement is F + 2·residual.
    const fitted = loads.map((f, i) => f + 2 * r.residuals[i]);
    const order = disp.map((_, i) => i).sort((a, b) => disp[a] - disp[b]);
    Charts.create(
      $("#stiff-chart"),
      {
        title: `Load test: measured and fitted (K_c = ${num(r.contact_stiffness_n_per_m1_5, 4)} N/m^1.5)`,
        height: 260,
        scales: { x: { time: false } },
        series: [
          { label: "δ_r", value: (u, v) => (v == null ? "–" : `${num(v, 4)} µm`) },
          { label: "measured F_r", stroke: "#1f5fbf", width: 0, points: { show: true, size: 7, fill: "#1f5fbf" }, value: (u, v) => `${num(v, 5)} N` },
          { label: "fitted (E21)", stroke: "#d1372c", width: 1.6, points: { show: false }, value: (u, v) => `${num(v, 5)} N` },
        ],
        axes: [{ label: "Rotor displacement δ_r [µm]" }, { label: "Applied load F_r [N]", size: 60 }],
      },
      [order.map((i) => disp[i]), order.map((i) => loads[i]), order.map((i) => fitted[i])]
    );
    Charts.create(
      $("#stiff-residuals"),
      {
        title: `Residuals per point (RMS ${num(r.rms_residual_n, 3)} N)`,
        height: 220,
        scales: { x: { time: false } },
        series: [
          { label: "F_r", value: (u, v) => (v == null ? "–" : `${num(v, 5)} N`) },
          { label: "residual", stroke: "#8a4fbf", fill: "#8a4fbf88", paths: uPlot.paths.bars({ size: [0.5, 18] }), points: { show: false }, value: (u, v) => `${num(v, 4)} N` },
        ],
        axes: [{ label: "Applied load F_r [N]" }, { label: "Residual [N per bearing]", size: 60 }],
      },
      [order.map((i) => loads[i]), order.map((i) => r.residuals[i])]
    );
    setStatus(st, "Fitted.", "ok");
  } catch (e) {
    showError(st, e, [form]);
    ident.stiff = null;
    $("#stiff-result").innerHTML = "";
    Charts.message($("#stiff-chart"), `No fit: ${e.message}`, true);
    Charts.message($("#stiff-residuals"), "No residuals.", true);
  }
});

$("#damp-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const form = ev.target;
  const st = $("#damp-status");
  clearErrors(form);
  let req;
  try {
    let t;
    try {
      t = parseTable($('[name="decay"]', form).value);
    } catch (e) {
      throw new ApiError(e.message, "time_s");
    }
    if (t.columns.length < 2) throw new ApiError("needs two columns: time [s], displacement [m]", "time_s");
    req = { time_s: t.columns[0], displacement_m: t.columns[1] };
    const p = parseInput($('[name="mass_kg"]', form));
    if (p.error) throw new ApiError(p.error, "mass_kg");
    if (p.value !== undefined) req.mass_kg = p.value;
  } catch (e) {
    showError(st, e, [form]);
    return;
  }
  ident.dampReq = req;
  setStatus(st, "Fitting…");
  try {
    const r = (ident.damp = await post("/v1/damping/fit", req));
    const kv = (k, v) => `<dt>${k}</dt><dd>${v}</dd>`;
    let h = '<dl class="kv">';
    h += kv("damping c", withUnit(r.damping_n_s_per_m, "N·s/m", 5));
    h += kv("95 % interval", `[${num(r.ci95[0], 5)}, ${num(r.ci95[1], 5)}] N·s/m`);
    h += kv("decay rate σ", withUnit(r.decay_rate_per_s, "1/s", 5));
    h += kv("damped frequency", withUnit(r.damped_frequency_hz, "Hz", 5));
    h += kv("damping ratio ζ", num(r.damping_ratio, 4));
    h += kv("peaks used", r.peaks);
    h += kv("RMS residual of ln A", num(r.rms_log_residual, 3));
    $("#damp-result").innerHTML = h + "</dl>";
    // The fitted envelope ±A·e^(−σt), A from the largest |x| in the first damped period.
    const ts = req.time_s;
    const xs = req.displacement_m;
    const t0 = ts[0];
    const firstPeriod = t0 + 1 / r.damped_frequency_hz;
    let a = 0;
    for (let i = 0; i < ts.length && ts[i] <= firstPeriod; i++) {
      const v = Math.abs(xs[i]) * Math.exp(r.decay_rate_per_s * (ts[i] - t0));
      if (v > a) a = v;
    }
    const stride = Math.max(1, Math.floor(ts.length / 4000));
    const t = [];
    const x = [];
    const up = [];
    const lo = [];
    for (let i = 0; i < ts.length; i += stride) {
      const env = a * Math.exp(-r.decay_rate_per_s * (ts[i] - t0)) * 1e6;
      t.push(ts[i]);
      x.push(xs[i] * 1e6);
      up.push(env);
      lo.push(-env);
    }
    Charts.create(
      $("#damp-chart"),
      {
        title: `Free decay and the fitted envelope (c = ${num(r.damping_n_s_per_m, 4)} N·s/m)`,
        height: 260,
        scales: { x: { time: false } },
        series: [
          { label: "t", value: (u, v) => (v == null ? "–" : `${num(v, 4)} s`) },
          { label: "measured", stroke: "#1f5fbf", width: 1, value: (u, v) => `${num(v, 4)} µm` },
          { label: "+A·e^(−σt)", stroke: "#d1372c", width: 1.6, dash: [6, 3], value: (u, v) => `${num(v, 4)} µm` },
          { label: "−A·e^(−σt)", stroke: "#d1372c", width: 1.6, dash: [6, 3], value: (u, v) => `${num(v, 4)} µm` },
        ],
        axes: [{ label: "Time [s]" }, { label: "Displacement [µm]", size: 60 }],
      },
      [t, x, up, lo]
    );
    setStatus(st, "Fitted.", "ok");
  } catch (e) {
    showError(st, e, [form]);
    ident.damp = null;
    $("#damp-result").innerHTML = "";
    Charts.message($("#damp-chart"), `No fit: ${e.message}`, true);
  }
});
Charts.message($("#stiff-chart"), "Fit the load test to see the measured and fitted curves.");
Charts.message($("#stiff-residuals"), "The residual of each point appears here.");
Charts.message($("#damp-chart"), "Paste, upload or take the example free decay, then fit.");
downloads(
  "ident",
  "identification",
  () => {
    const out = [];
    if (ident.stiff) {
      out.push(["load_n", "displacement_m", "residual_n"]);
      ident.stiffReq.measurements.forEach((m, i) => out.push([m.load_n, m.displacement_m, ident.stiff.residuals[i]]));
    }
    if (ident.damp) {
      out.push(["damping_n_s_per_m", "ci95_low", "ci95_high", "decay_rate_per_s", "damped_frequency_hz", "damping_ratio", "peaks"]);
      const d = ident.damp;
      out.push([d.damping_n_s_per_m, d.ci95[0], d.ci95[1], d.decay_rate_per_s, d.damped_frequency_hz, d.damping_ratio, d.peaks]);
    }
    return out.length ? rows(out) : null;
  },
  () => (ident.stiff || ident.damp ? { stiffness: ident.stiff, damping: ident.damp } : null)
);

// ---------------------------------------------------------------- tabs and keys

const views = ["runup", "steady", "compare", "signal", "ident"];
function show(view) {
  for (const v of views) {
    $(`#view-${v}`).hidden = v !== view;
    $(`#tab-${v}`).setAttribute("aria-selected", String(v === view));
    $(`#tab-${v}`).tabIndex = v === view ? 0 : -1;
  }
  if (location.hash !== `#${view}`) history.replaceState(null, "", `${location.pathname}${location.search}#${view}`);
  window.dispatchEvent(new Event("resize"));
}
for (const v of views) $(`#tab-${v}`).addEventListener("click", () => show(v));
$("#tabs").addEventListener("keydown", (e) => {
  const i = views.findIndex((v) => $(`#tab-${v}`) === document.activeElement);
  if (i < 0 || (e.key !== "ArrowRight" && e.key !== "ArrowLeft")) return;
  const j = (i + (e.key === "ArrowRight" ? 1 : views.length - 1)) % views.length;
  show(views[j]);
  $(`#tab-${views[j]}`).focus();
});
document.addEventListener("keydown", (e) => {
  if (e.altKey && e.key >= "1" && e.key <= String(views.length)) {
    show(views[Number(e.key) - 1]);
    e.preventDefault();
  } else if (e.key === "Escape" && runup.controller) runup.controller.abort();
});

buildModelPanel();
show(views.includes(location.hash.slice(1)) ? location.hash.slice(1) : "runup");
checkApi();
