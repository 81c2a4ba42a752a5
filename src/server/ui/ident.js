"use strict";
// The identification view: a static load test (POST /v1/stiffness/fit, E21/E22) and a free
// decay (POST /v1/damping/fit, E23), with intervals, residuals and the fitted curves. Uses app.js.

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
