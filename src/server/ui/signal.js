"use strict";
// The measured-signal view: a CSV upload (or a /v1/simulate signal), its labelled spectrum
// from POST /v1/spectrum. Uses app.js.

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
