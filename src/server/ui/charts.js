"use strict";
// Chart helpers around the vendored uPlot (ui/uplot/): one chart per host element, resized with
// its box, a message instead of a blank chart, a PNG of the chart with its title and legend, the
// annotation layers (markers, vertical lines, arrows, labels) drawn in uPlot's draw hook, and
// equal axes for an x–y chart.
const Charts = (() => {
  const PALETTE = ["#1f5fbf", "#d1372c", "#2a9d3f", "#8a4fbf", "#e08a00", "#7b5a3c", "#d94f9c", "#139aa8"];
  const live = new Map(); // host element -> uPlot

  function hostWidth(host) {
    const box = host.parentElement;
    const w = (box ? box.clientWidth : host.clientWidth) - 14;
    return Math.max(300, Math.floor(w));
  }

  /** Replaces whatever `host` shows with a message (an empty state or an error). */
  function message(host, text, isError) {
    destroy(host);
    host.innerHTML = "";
    const div = document.createElement("div");
    div.className = "chart-msg" + (isError ? " error" : "");
    div.textContent = text;
    host.appendChild(div);
  }

  function destroy(host) {
    const u = live.get(host);
    if (u) {
      u.destroy();
      live.delete(host);
    }
  }

  /** A new uPlot in `host` (replacing the old one), with a PNG button. */
  function create(host, opts, data) {
    destroy(host);
    host.innerHTML = "";
    const width = opts.width || hostWidth(host);
    const u = new uPlot(Object.assign({ height: 300 }, opts, { width }), data, host);
    u._square = !!opts.square;
    live.set(host, u);
    if (host.parentElement) observer.observe(host.parentElement);
    const tools = document.createElement("div");
    tools.className = "chart-tools";
    const b = document.createElement("button");
    b.type = "button";
    b.textContent = "PNG";
    b.title = "Download this chart as a PNG image";
    b.addEventListener("click", () => download(pngName(opts.title), png(u), true));
    tools.appendChild(b);
    host.appendChild(tools);
    return u;
  }

  function get(host) {
    return live.get(host) || null;
  }

  function pngName(title) {
    return (title || "chart").toLowerCase().replace(/[^a-z0-9]+/g, "-").replace(/^-|-$/g, "") + ".png";
  }

  // Each chart follows its box's width (window resizes, a view shown after being hidden).
  const observer = new ResizeObserver((entries) => {
    for (const e of entries) {
      const host = e.target.querySelector(".chart");
      const u = host && live.get(host);
      if (!u || e.contentRect.width === 0) continue;
      const w = hostWidth(host);
      if (Math.abs(w - u.width) > 4) u.setSize({ width: w, height: u._square ? Math.min(w - 60, u.height) : u.height });
    }
  });

  /** The chart as a PNG data URL: white background, title, the canvas, and the legend. */
  function png(u) {
    const src = u.ctx.canvas;
    const r = src.width / u.width; // uPlot's pixel ratio
    const shown = u.series.slice(1).filter((s) => s.show !== false && s.label);
    const cols = Math.max(1, Math.floor(u.width / 150));
    const rows = Math.ceil(shown.length / cols);
    const titleH = 26 * r;
    const legendH = (rows * 18 + 8) * r;
    const out = document.createElement("canvas");
    out.width = src.width;
    out.height = src.height + titleH + legendH;
    const c = out.getContext("2d");
    c.fillStyle = "#fff";
    c.fillRect(0, 0, out.width, out.height);
    c.fillStyle = "#1d2330";
    c.font = `600 ${13 * r}px sans-serif`;
    c.textAlign = "center";
    c.textBaseline = "middle";
    c.fillText(u.root.querySelector(".u-title")?.textContent || "", out.width / 2, titleH / 2);
    c.drawImage(src, 0, titleH);
    c.font = `${12 * r}px sans-serif`;
    c.textAlign = "left";
    shown.forEach((s, i) => {
      const x = (i % cols) * 150 * r + 10 * r;
      const y = src.height + titleH + (Math.floor(i / cols) * 18 + 12) * r;
      const stroke = typeof s._stroke === "string" ? s._stroke : typeof s.stroke === "function" ? s.stroke(u, u.series.indexOf(s)) : s.stroke;
      const fill = typeof s._fill === "string" ? s._fill : null;
      c.strokeStyle = stroke || fill || "#333";
      c.lineWidth = 2 * r;
      c.setLineDash((s.dash || []).map((d) => d * r));
      c.beginPath();
      c.moveTo(x, y);
      c.lineTo(x + 24 * r, y);
      c.stroke();
      c.setLineDash([]);
      c.fillStyle = "#1d2330";
      c.fillText(s.label, x + 30 * r, y);
    });
    return out.toDataURL("image/png");
  }

  /** Saves `content` (a string, or a data URL when `isUrl`) as `name`. */
  function download(name, content, isUrl, type) {
    const a = document.createElement("a");
    let url = content;
    if (!isUrl) url = URL.createObjectURL(new Blob([content], { type: type || "text/plain" }));
    a.href = url;
    a.download = name;
    document.body.appendChild(a);
    a.click();
    a.remove();
    if (!isUrl) setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  /**
   * A draw hook for annotations. `get()` returns a list of
   *   {kind: "vline", x, color, dash, label}            a vertical line across the plot
   *   {kind: "point", x, y, color, label, scale}        a ringed marker with a label
   *   {kind: "arrow", x, y0, y1, color, label, scale}   a vertical arrow (a jump)
   *   {kind: "text", x, y, color, label, scale}         a label above a point
   * in data units (`scale`: the y scale's key, default "y").
   */
  function annotations(get) {
    return (u) => {
      const items = get() || [];
      if (!items.length) return;
      const c = u.ctx;
      const r = u.ctx.canvas.width / u.width;
      const { left, top, width, height } = u.bbox;
      c.save();
      c.beginPath();
      c.rect(left, top, width, height);
      c.clip();
      c.font = `${11 * r}px sans-serif`;
      c.textBaseline = "bottom";
      const placed = [];
      for (const a of items) {
        const sx = u.valToPos(a.x, "x", true);
        if (!Number.isFinite(sx) || sx < left - 1 || sx > left + width + 1) continue;
        c.strokeStyle = c.fillStyle = a.color || "#555";
        c.lineWidth = 1.5 * r;
        if (a.kind === "vline") {
          c.setLineDash((a.dash || [2, 3]).map((d) => d * r));
          c.beginPath();
          c.moveTo(sx, top);
          c.lineTo(sx, top + height);
          c.stroke();
          c.setLineDash([]);
          if (a.label) {
            // Horizontal labels along the top, moved down a row when they would overlap.
            const w = c.measureText(a.label).width + 6 * r;
            let row = 0;
            while (row < 5 && placed.some((p) => p.row === row && sx < p.x1 && sx + w > p.x0)) row++;
            placed.push({ row, x0: sx, x1: sx + w });
            const y = top + (14 + 13 * row) * r;
            c.fillStyle = "rgba(255,255,255,0.85)";
            c.fillRect(sx + 2 * r, y - 12 * r, w - 2 * r, 13 * r);
            c.fillStyle = a.color || "#555";
            c.fillText(a.label, sx + 4 * r, y);
          }
          continue;
        }
        const key = a.scale || "y";
        if (a.kind === "arrow") {
          const y0 = u.valToPos(a.y0, key, true);
          const y1 = u.valToPos(a.y1, key, true);
          c.beginPath();
          c.moveTo(sx, y0);
          c.lineTo(sx, y1);
          c.stroke();
          const d = y1 > y0 ? -1 : 1;
          c.beginPath();
          c.moveTo(sx, y1);
          c.lineTo(sx - 4 * r, y1 + d * 7 * r);
          c.lineTo(sx + 4 * r, y1 + d * 7 * r);
          c.closePath();
          c.fill();
          if (a.label) c.fillText(a.label, sx + 5 * r, (y0 + y1) / 2);
          continue;
        }
        const sy = u.valToPos(a.y, key, true);
        if (!Number.isFinite(sy)) continue;
        if (a.kind === "point") {
          c.beginPath();
          c.arc(sx, sy, 5 * r, 0, 2 * Math.PI);
          c.stroke();
        }
        if (a.label) {
          c.textAlign = "center";
          c.fillText(a.label, sx, sy - 6 * r);
          c.textAlign = "left";
        }
      }
      c.restore();
    };
  }

  /** Sets equal x and y units on an x–y chart showing [x0, x1] × [y0, y1] at least. */
  function equalAspect(u, x0, x1, y0, y1) {
    const w = u.bbox.width;
    const h = u.bbox.height;
    if (!(w > 0 && h > 0)) return;
    const cx = (x0 + x1) / 2;
    const cy = (y0 + y1) / 2;
    let hx = (x1 - x0) / 2;
    let hy = (y1 - y0) / 2;
    if (hx / w > hy / h) hy = (hx * h) / w;
    else hx = (hy * w) / h;
    u.batch(() => {
      u.setScale("x", { min: cx - hx, max: cx + hx });
      u.setScale("y", { min: cy - hy, max: cy + hy });
    });
  }

  return { PALETTE, create, get, message, destroy, png, download, annotations, equalAspect };
})();
