"use strict";
// The steady state at one speed (POST /v1/solve and /v1/spectrum: the orbit and x(t), y(t)
// from the E13 coefficients, the line spectrum) and healthy vs defective (POST /v1/compare).
// Uses app.js.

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
  // The clearance circle: radius δ0 = (radial clearance)/2 about the bearing's centre.
  const clearanceUm = (steady.request.model.bearing.radial_clearance_m ?? 2e-6) * 0.5e6;
  const cx = [];
  const cy = [];
  for (let i = 0; i <= 180 && clearanceUm > 0; i++) {
    cx.push(clearanceUm * Math.cos((2 * Math.PI * i) / 180));
    cy.push(clearanceUm * Math.sin((2 * Math.PI * i) / 180));
  }
  const facets = [{ scale: "x", auto: false }, { scale: "y", auto: false }];
  const u = Charts.create(
    $("#steady-orbit"),
    {
      title: `Orbit at ${num(r.speed_rpm, 5)} rpm`,
      mode: 2,
      height: 330,
      square: true,
      scales: { x: { time: false, auto: false }, y: { auto: false } },
      series: [
        {},
        { label: "orbit (one period)", stroke: "#1f5fbf", width: 2, points: { show: false }, paths: uPlot.paths.linear(), facets },
        { label: `clearance circle (δ₀ = ${num(clearanceUm, 3)} µm)`, stroke: "#7a8699", width: 1.2, dash: [5, 4], points: { show: false }, paths: uPlot.paths.linear(), facets },
      ],
      axes: [{ label: "x [µm]" }, { label: "y [µm] (gravity −y)", size: 56 }],
      legend: { show: true, live: false },
      cursor: { show: false },
    },
    [null, [ox, oy], [cx, cy]]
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
      title: "x(t), y(t) over two periods (each on its own axis)",
      height: 260,
      scales: { x: { time: false }, ux: {}, uy: {} },
      series: [
        { label: "t", value: (u, v) => (v == null ? "–" : `${num(v, 4)} ms`) },
        { label: "x(t) (left)", scale: "ux", stroke: "#1f5fbf", width: 1.6, value: (u, v) => `${num(v, 4)} µm` },
        { label: "y(t) (right)", scale: "uy", stroke: "#d1372c", width: 1.6, value: (u, v) => `${num(v, 4)} µm` },
      ],
      axes: [
        { label: "Time [ms]" },
        { scale: "ux", label: "x [µm]", size: 56, stroke: "#1f5fbf" },
        { scale: "uy", label: "y [µm]", size: 60, side: 1, stroke: "#d1372c", grid: { show: false } },
      ],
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
