"use strict";
// The run-up / run-down view: POST /v1/sweep read as an NDJSON stream, the curves redrawn as
// points arrive, Stop (an AbortController: the server stops when the stream is dropped), and the
// summary's peaks, folds, jumps and linearised resonances (E17–E20) marked. Uses app.js.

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
