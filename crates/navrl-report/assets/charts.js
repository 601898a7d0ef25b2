/* navrl report: learning curves on canvas.
 *
 * Each run arrives downsampled (per-bucket min/mean/max, or every row when short). The page
 * smooths the bucket means with a debiased exponential moving average (TensorBoard's rule,
 * span proportional to the series length), re-buckets whatever is visible to the canvas
 * width (so a zoom shows finer detail, down to single episodes when they were sent), and
 * draws the envelope, the raw means and the smoothed line. With several runs it draws the
 * mean ± standard deviation across runs computed in Rust on a common grid. Drag to zoom
 * (all charts follow), double-click to reset. */
"use strict";

NR.ema = function (ys, s) {
  if (!(s > 0)) return ys;
  const n = ys.length;
  const span = 1 + s * n / 20;
  const w = 1 - 2 / (span + 1);
  const out = new Array(n);
  let last = 0, k = 0;
  for (let i = 0; i < n; i++) {
    const v = ys[i];
    if (v === null || v === undefined) { out[i] = null; continue; }
    last = last * w + (1 - w) * v;
    k++;
    out[i] = last / (1 - Math.pow(w, k));
  }
  return out;
};

/** Index of the first x >= v in a sorted array with possible nulls treated as +inf. */
function lowerBound(xs, v) {
  let lo = 0, hi = xs.length;
  while (lo < hi) {
    const m = (lo + hi) >> 1;
    if (xs[m] !== null && xs[m] < v) lo = m + 1; else hi = m;
  }
  return lo;
}

/** Re-buckets the part of a series inside [x0, x1] into at most nb buckets. `cols` are
 * {ys, mode} with mode "min", "max" or "mean"; returns {x, ys: [..]} with one point of
 * margin on each side so lines run to the frame. */
NR.rebucket = function (xs, cols, x0, x1, nb) {
  const i0 = Math.max(0, lowerBound(xs, x0) - 1);
  const i1 = Math.min(xs.length, lowerBound(xs, x1) + 1);
  if (i1 - i0 <= nb) {
    return { x: xs.slice(i0, i1), ys: cols.map((c) => c.ys.slice(i0, i1)) };
  }
  const width = (x1 - x0) / nb;
  const bx = [], bys = cols.map(() => []);
  let cur = -1, sx = 0, cx = 0;
  const acc = cols.map(() => ({ v: null, n: 0 }));
  const flush = () => {
    if (cur < 0 || cx === 0) return;
    bx.push(sx / cx);
    cols.forEach((c, j) => {
      const a = acc[j];
      bys[j].push(a.n === 0 ? null : c.mode === "mean" ? a.v / a.n : a.v);
      a.v = null; a.n = 0;
    });
    sx = 0; cx = 0;
  };
  for (let i = i0; i < i1; i++) {
    const x = xs[i];
    if (x === null) continue;
    const b = Math.floor((x - x0) / width);
    if (b !== cur) { flush(); cur = b; }
    sx += x; cx++;
    cols.forEach((c, j) => {
      const v = c.ys[i];
      if (v === null || v === undefined) return;
      const a = acc[j];
      if (a.n === 0) a.v = c.mode === "mean" ? 0 : v;
      if (c.mode === "mean") a.v += v;
      else if (c.mode === "min") a.v = Math.min(a.v, v);
      else a.v = Math.max(a.v, v);
      a.n++;
    });
  }
  flush();
  return { x: bx, ys: bys };
};

NR.Charts = class {
  /** `parent`: another Charts whose toolbar, axis, smoothing and zoom this one follows. */
  constructor(root, curves, runs, parent) {
    this.curves = curves;
    this.runs = runs;
    this.parent = parent || null;
    this.children = [];
    this.multi = curves.runs.length > 1 && curves.aggregate && Object.keys(curves.aggregate).length > 0;
    this.state = parent ? parent.state : { axis: curves.axes[0], smoothing: 0.6, mode: this.multi ? "aggregate" : "runs", xrange: null };
    if (parent) parent.children.push(this);
    this.columns = [];
    for (const r of curves.runs) for (const c of r.columns) if (!this.columns.includes(c)) this.columns.push(c);
    this.cache = new Map();
    this.charts = [];
    if (!parent) this.buildToolbar(root);
    const grid = NR.el("div", { class: "charts" });
    root.appendChild(grid);
    for (const col of this.columns) this.charts.push(this.makeChart(grid, col));
    if (!parent) window.addEventListener("resize", () => this.drawAll());
    this.drawSelf();
  }

  buildToolbar(root) {
    const bar = NR.el("div", { class: "toolbar" });
    if (this.curves.axes.length > 1) {
      const sel = NR.el("select", { "aria-label": "x axis", onchange: (e) => { this.state.axis = e.target.value; this.state.xrange = null; this.drawAll(); } },
        this.curves.axes.map((a) => NR.el("option", { value: a, text: NR.metricTitle(a) })));
      bar.appendChild(NR.el("label", {}, ["x axis", sel]));
    }
    const val = NR.el("span", { class: "time", text: this.state.smoothing.toFixed(2) });
    const slider = NR.el("input", { type: "range", min: 0, max: 0.99, step: 0.01, value: this.state.smoothing, "aria-label": "smoothing",
      oninput: (e) => { this.state.smoothing = Number(e.target.value); val.textContent = this.state.smoothing.toFixed(2); this.drawAll(); } });
    bar.appendChild(NR.el("label", {}, ["smoothing", slider, val]));
    if (this.multi) {
      const sel = NR.el("select", { "aria-label": "runs shown", onchange: (e) => { this.state.mode = e.target.value; this.drawAll(); } }, [
        NR.el("option", { value: "aggregate", text: "mean ± sd across runs" }),
        NR.el("option", { value: "runs", text: "each run" }),
      ]);
      bar.appendChild(NR.el("label", {}, ["show", sel]));
    }
    this.resetBtn = NR.el("button", { type: "button", text: "reset zoom", style: "display:none", onclick: () => { this.state.xrange = null; this.drawAll(); } });
    bar.appendChild(this.resetBtn);
    bar.appendChild(NR.el("span", { class: "note", text: "drag on a chart to zoom, double-click to reset" }));
    const legend = NR.el("div", { class: "legend" });
    this.legend = legend;
    root.appendChild(bar);
    root.appendChild(legend);
  }

  drawLegend() {
    const items = [];
    const swatch = (c) => NR.el("span", { class: "run-dot", style: `background:${c}` });
    if (this.multi && this.state.mode === "aggregate") {
      items.push(NR.el("span", {}, [swatch("#111827"), `mean ± sd of ${this.curves.runs.length} runs`]));
    }
    this.curves.runs.forEach((r, i) => items.push(NR.el("span", {}, [swatch(NR.runColor(i)), r.name + (r.buckets < r.rows ? ` (${r.rows.toLocaleString("en-US")} episodes in ${r.buckets} buckets)` : "")])));
    this.legend.replaceChildren(...items);
  }

  makeChart(grid, col) {
    const canvas = NR.el("canvas", { "data-column": col });
    const tip = NR.el("div", { class: "tip", style: "display:none" });
    const card = NR.el("div", { class: "chart", "data-column": col }, [
      NR.el("h3", {}, [NR.metricTitle(col), NR.el("span", { class: "col", text: col })]), canvas, tip]);
    grid.appendChild(card);
    const chart = { col, canvas, tip, card, drag: null, hover: null, frame: null };
    canvas.addEventListener("mousedown", (e) => { chart.drag = { a: e.offsetX, b: e.offsetX }; });
    canvas.addEventListener("mousemove", (e) => {
      if (chart.drag) { chart.drag.b = e.offsetX; chart.hover = null; } else chart.hover = e.offsetX;
      this.draw(chart);
    });
    canvas.addEventListener("mouseleave", () => { chart.hover = null; chart.drag = null; this.draw(chart); });
    canvas.addEventListener("mouseup", () => {
      const d = chart.drag; chart.drag = null;
      if (d && Math.abs(d.b - d.a) > 6 && chart.frame) {
        const f = chart.frame;
        const xa = f.x0 + (Math.min(d.a, d.b) - f.left) / f.pw * (f.x1 - f.x0);
        const xb = f.x0 + (Math.max(d.a, d.b) - f.left) / f.pw * (f.x1 - f.x0);
        this.state.xrange = [Math.max(f.x0, xa), Math.min(f.x1, xb)];
        this.drawAll();
      } else this.draw(chart);
    });
    canvas.addEventListener("dblclick", () => { this.state.xrange = null; this.drawAll(); });
    return chart;
  }

  /** Smoothed series of one column for the current axis: [{name, color, x, mean, lo, hi, sm, agg}]. */
  series(col) {
    const { axis, smoothing, mode } = this.state;
    const key = `${axis}|${col}|${smoothing}|${mode}`;
    if (this.cache.has(key)) return this.cache.get(key);
    const out = [];
    this.curves.runs.forEach((r, i) => {
      const x = r.x[axis], y = r.y[col];
      if (!x || !y) return;
      out.push({ name: r.name, color: NR.runColor(i), x, mean: y.mean, lo: y.lo, hi: y.hi, sm: NR.ema(y.mean, smoothing), agg: false });
    });
    const ag = this.multi && mode === "aggregate" && this.curves.aggregate[axis] && this.curves.aggregate[axis].y[col];
    if (ag) {
      const x = this.curves.aggregate[axis].x;
      out.push({ name: "mean", color: "#111827", x, mean: ag.mean, lo: NR.ema(ag.lo, smoothing), hi: NR.ema(ag.hi, smoothing), sm: NR.ema(ag.mean, smoothing), runsAt: ag.runs, agg: true });
    }
    // A 0/1 column (success) is drawn as its smoothed rate only: the raw 0/1 line says nothing.
    for (const s of out) s.binary = s.mean.every((v) => v === null || v === 0 || v === 1);
    this.cache.set(key, out);
    if (this.cache.size > 64) this.cache.delete(this.cache.keys().next().value);
    return out;
  }

  drawAll() {
    if (this.parent) return this.parent.drawAll();
    this.drawSelf();
    for (const c of this.children) c.drawSelf();
  }

  drawSelf() {
    if (this.resetBtn) this.resetBtn.style.display = this.state.xrange ? "" : "none";
    if (this.legend) this.drawLegend();
    for (const c of this.charts) this.draw(c);
  }

  draw(chart) {
    const { ctx, w, h } = NR.fitCanvas(chart.canvas, 210);
    const all = this.series(chart.col);
    const left = 56, right = 14, top = 8, bottom = 26;
    const pw = w - left - right, ph = h - top - bottom;
    ctx.clearRect(0, 0, w, h);
    let x0 = Infinity, x1 = -Infinity;
    for (const s of all) for (const v of s.x) if (v !== null) { if (v < x0) x0 = v; if (v > x1) x1 = v; }
    if (!(x1 >= x0)) { ctx.fillStyle = "#98a2b3"; ctx.fillText("no data", left + 8, top + 18); return; }
    if (this.state.xrange) [x0, x1] = this.state.xrange;
    if (x1 === x0) { x0 -= 0.5; x1 += 0.5; }
    const aggMode = this.multi && this.state.mode === "aggregate";
    if (!all.length) { ctx.fillStyle = "#98a2b3"; ctx.fillText(`no ${this.state.axis} column`, left + 8, top + 18); return; }
    const nb = Math.max(20, Math.floor(pw / 1.5));
    const vis = all.map((s) => {
      const showBand = s.agg || (!aggMode && s.lo && !s.binary);
      const cols = [{ ys: s.mean, mode: "mean" }, { ys: s.sm, mode: "mean" }];
      if (showBand) cols.push({ ys: s.lo || s.mean, mode: s.agg ? "mean" : "min" }, { ys: s.hi || s.mean, mode: s.agg ? "mean" : "max" });
      const b = NR.rebucket(s.x, cols, x0, x1, nb);
      return { s, x: b.x, mean: b.ys[0], sm: b.ys[1], lo: showBand ? b.ys[2] : null, hi: showBand ? b.ys[3] : null };
    });
    let y0 = Infinity, y1 = -Infinity;
    const grow = (arr, xs) => { if (!arr) return; arr.forEach((v, i) => { if (v !== null && xs[i] >= x0 && xs[i] <= x1) { if (v < y0) y0 = v; if (v > y1) y1 = v; } }); };
    for (const v of vis) { grow(v.lo, v.x); grow(v.hi, v.x); grow(v.s.binary ? v.sm : v.mean, v.x); grow(v.sm, v.x); }
    if (!(y1 >= y0)) { y0 = 0; y1 = 1; }
    if (all.every((s) => s.binary)) { y0 = Math.min(0, y0); y1 = Math.max(1, y1); }
    const pad = (y1 - y0) * 0.06 || Math.abs(y0) * 0.1 || 1;
    y0 -= pad; y1 += pad;
    const X = (x) => left + (x - x0) / (x1 - x0) * pw;
    const Y = (y) => top + (1 - (y - y0) / (y1 - y0)) * ph;
    chart.frame = { left, pw, x0, x1 };
    // grid and ticks
    ctx.font = "11px system-ui, 'DejaVu Sans', sans-serif";
    ctx.lineWidth = 1;
    ctx.strokeStyle = "#eef0f5"; ctx.fillStyle = "#7a8296";
    ctx.textAlign = "right"; ctx.textBaseline = "middle";
    for (const t of NR.ticks(y0, y1, 4)) {
      const y = Math.round(Y(t)) + 0.5;
      ctx.beginPath(); ctx.moveTo(left, y); ctx.lineTo(left + pw, y); ctx.stroke();
      ctx.fillText(NR.fmt(t), left - 6, y);
    }
    ctx.textAlign = "center"; ctx.textBaseline = "top";
    for (const t of NR.ticks(x0, x1, Math.max(2, Math.floor(pw / 90)))) {
      const x = Math.round(X(t)) + 0.5;
      ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + ph); ctx.stroke();
      ctx.fillText(NR.fmt(t), x, top + ph + 6);
    }
    ctx.strokeStyle = "#cfd4e0";
    ctx.beginPath(); ctx.moveTo(left + 0.5, top); ctx.lineTo(left + 0.5, top + ph + 0.5); ctx.lineTo(left + pw, top + ph + 0.5); ctx.stroke();
    ctx.save();
    ctx.beginPath(); ctx.rect(left, top, pw, ph); ctx.clip();
    const line = (xs, ys, color, width) => {
      ctx.strokeStyle = color; ctx.lineWidth = width; ctx.lineJoin = "round";
      ctx.beginPath();
      let pen = false;
      for (let i = 0; i < xs.length; i++) {
        if (ys[i] === null || xs[i] === null) { pen = false; continue; }
        if (pen) ctx.lineTo(X(xs[i]), Y(ys[i])); else { ctx.moveTo(X(xs[i]), Y(ys[i])); pen = true; }
      }
      ctx.stroke();
    };
    const band = (xs, lo, hi, color) => {
      ctx.fillStyle = color;
      let i = 0;
      while (i < xs.length) {
        while (i < xs.length && (lo[i] === null || hi[i] === null)) i++;
        const s = i;
        while (i < xs.length && lo[i] !== null && hi[i] !== null) i++;
        if (i - s < 1) continue;
        ctx.beginPath();
        ctx.moveTo(X(xs[s]), Y(hi[s]));
        for (let k = s + 1; k < i; k++) ctx.lineTo(X(xs[k]), Y(hi[k]));
        for (let k = i - 1; k >= s; k--) ctx.lineTo(X(xs[k]), Y(lo[k]));
        ctx.closePath(); ctx.fill();
      }
    };
    for (const v of vis) {
      const c = v.s.color;
      if (v.s.agg) {
        band(v.x, v.lo, v.hi, "rgba(17,24,39,0.13)");
        line(v.x, v.sm, c, 2.4);
      } else if (aggMode) {
        line(v.x, v.sm, NR.alpha(c, 0.55), 1.2);
      } else {
        if (v.lo) band(v.x, v.lo, v.hi, NR.alpha(c, 0.10));
        if (!v.s.binary && this.state.smoothing > 0) line(v.x, v.mean, NR.alpha(c, 0.30), 1);
        line(v.x, v.sm, c, 2);
      }
    }
    if (chart.drag) {
      ctx.fillStyle = "rgba(79,70,229,0.12)";
      const a = Math.min(chart.drag.a, chart.drag.b), b = Math.max(chart.drag.a, chart.drag.b);
      ctx.fillRect(a, top, b - a, ph);
    }
    ctx.restore();
    // hover: a cursor line and the values under it
    if (chart.hover !== null && chart.hover >= left && chart.hover <= left + pw) {
      const xv = x0 + (chart.hover - left) / pw * (x1 - x0);
      ctx.strokeStyle = "#9aa3b8"; ctx.lineWidth = 1; ctx.setLineDash([3, 3]);
      ctx.beginPath(); ctx.moveTo(chart.hover + 0.5, top); ctx.lineTo(chart.hover + 0.5, top + ph); ctx.stroke();
      ctx.setLineDash([]);
      const rows = [NR.el("div", {}, [NR.el("b", { text: `${NR.metricTitle(this.state.axis)} ${NR.fmt(xv)}` })])];
      for (const v of vis) {
        let i = Math.min(v.x.length - 1, lowerBound(v.x, xv));
        if (i > 0 && Math.abs(v.x[i - 1] - xv) < Math.abs(v.x[i] - xv)) i--;
        if (i < 0 || v.sm[i] === null || v.sm[i] === undefined) continue;
        ctx.fillStyle = v.s.color;
        ctx.beginPath(); ctx.arc(X(v.x[i]), Y(v.sm[i]), 3.2, 0, 2 * Math.PI); ctx.fill();
        let text = `${v.s.agg ? "mean" : v.s.name}: ${NR.fmt(v.sm[i])}`;
        if (v.lo && v.lo[i] !== null) text += v.s.agg ? `  (± ${NR.fmt((v.hi[i] - v.lo[i]) / 2)})` : `  [${NR.fmt(v.lo[i])}, ${NR.fmt(v.hi[i])}]`;
        rows.push(NR.el("div", {}, [NR.el("span", { class: "run-dot", style: `background:${v.s.color}` }), text]));
      }
      chart.tip.replaceChildren(...rows);
      chart.tip.style.display = "";
      const tw = chart.tip.offsetWidth;
      const px = chart.hover + 14 + tw > w ? chart.hover - tw - 10 : chart.hover + 14;
      chart.tip.style.left = px + 10 + "px";
      chart.tip.style.top = "34px";
    } else chart.tip.style.display = "none";
  }
};
