"use strict";
// The lab dashboard's shared part: a client of the REST API only (same origin, or
// `?api=http://host:port`). Number formatting, the API calls, a 400's message beside the field it
// names, the model panel (the `model` object of every request), view parameters and downloads.
// The views are runup.js, steady.js, signal.js and ident.js; main.js starts the page.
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
      ["unbalance_kg_m", "Unbalance mᵤ·e (whole rotor)", "kg·m", 0],
      ["unbalance_phase_rad", "Unbalance phase", "rad", 0],
    ],
  },
  {
    key: "defect",
    title: "Local defect",
    optional: true,
    fields: [
      ["race", "Race", "", "outer", "choice", ["outer", "inner", "ball"]],
      ["center_rad", "Centre angle (race)", "rad", DEFECT_DEFAULT.center],
      ["span_rad", "Span", "rad", DEFECT_DEFAULT.span],
      ["depth_m", "Depth", "m", 1e-4],
      ["ball", "Ball (ball defect)", "", 0, "int"],
      ["spin_phase_rad", "Spin phase ψ₀ (ball defect)", "rad", 0],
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
