/* navrl report: shared helpers (DOM, number formatting, ticks, colours). No dependencies. */
"use strict";
const NR = {};

/** Creates an element: el("div", {class: "x", onclick: f}, [children or strings]). */
NR.el = function (tag, attrs, children) {
  const svg = tag.startsWith("svg:");
  const e = svg ? document.createElementNS("http://www.w3.org/2000/svg", tag.slice(4)) : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of [].concat(children || [])) {
    if (c === null || c === undefined) continue;
    e.appendChild(typeof c === "string" || typeof c === "number" ? document.createTextNode(String(c)) : c);
  }
  return e;
};
NR.svg = (tag, attrs, children) => NR.el("svg:" + tag, attrs, children);

/** A number for people: 3 significant digits, k/M suffixes for large magnitudes. */
NR.fmt = function (v, digits) {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (typeof v !== "number") return String(v);
  const d = digits || 3;
  const a = Math.abs(v);
  const trim = (s) => (s.includes(".") ? s.replace(/0+$/, "").replace(/\.$/, "") : s);
  if (a >= 1e6) return trim((v / 1e6).toPrecision(d)) + "M";
  if (a >= 1e4) return trim((v / 1e3).toPrecision(d)) + "k";
  if (Number.isInteger(v)) return String(v);
  if (a >= 100) return v.toFixed(1);
  if (a === 0) return "0";
  if (a < 1e-3) return v.toExponential(2).replace(/\.?0+e/, "e");
  return String(Number(v.toPrecision(d)));
};
/** A number in full (for tables): integers as is, floats to 4 significant digits. */
NR.fmtFull = function (v) {
  if (typeof v !== "number") return v === null || v === undefined ? "–" : String(v);
  if (Number.isInteger(v)) return v.toLocaleString("en-US");
  return String(Number(v.toPrecision(4)));
};

/** About `n` "nice" ticks covering [lo, hi] (1, 2, 5 × 10^k steps). */
NR.ticks = function (lo, hi, n) {
  if (!(hi > lo)) return [lo];
  const raw = (hi - lo) / Math.max(1, n);
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const f = raw / mag;
  const step = (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * mag;
  if (!(step > 0) || !Number.isFinite(step) || !Number.isFinite(lo)) return [lo, hi];
  // Count the ticks rather than add steps until past `hi`: a step below the precision of
  // `lo` (a nearly flat series far from 0) would never get there.
  const first = Math.ceil(lo / step) * step;
  const k = Math.min(1000, Math.floor((hi - first) / step + 1e-9));
  const out = [];
  for (let i = 0; i <= k; i++) {
    const t = first + i * step;
    out.push(Math.abs(t) < step * 1e-9 ? 0 : t);
  }
  return out.length ? out : [lo];
};

/** Colours of runs, in order. */
NR.palette = ["#4f46e5", "#e11d48", "#059669", "#d97706", "#0891b2", "#7c3aed", "#db2777", "#65a30d"];
NR.runColor = (i) => NR.palette[i % NR.palette.length];
/** A colour with alpha, from #rrggbb. */
NR.alpha = function (hex, a) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255},${(n >> 8) & 255},${n & 255},${a})`;
};
/** Sapientino's colour names (gym-sapientino's map letters) to screen colours. */
NR.cellColors = {
  red: "#ef4444", green: "#22c55e", blue: "#3b82f6", yellow: "#facc15", pink: "#f9a8d4",
  orange: "#f97316", brown: "#92400e", gray: "#9ca3af", grey: "#9ca3af", purple: "#a855f7",
  wall: "#334155",
};
NR.colorOf = (name, fallback) => NR.cellColors[String(name).toLowerCase()] || fallback || "#94a3b8";

/** Sets up a canvas for its CSS size at the device pixel ratio; returns its 2D context. */
NR.fitCanvas = function (canvas, cssHeight) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(50, canvas.clientWidth || canvas.parentElement.clientWidth || 600);
  const h = cssHeight;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  canvas.style.height = h + "px";
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w, h };
};

/** A small inline icon for buttons (fonts may lack the media-control glyphs). */
NR.icon = function (name) {
  const d = {
    first: "M2 2h2.2v10H2z M12 2 5 7l7 5z", prev: "M11 2 4 7l7 5z", next: "M3 2l7 5-7 5z",
    last: "M9.8 2H12v10H9.8z M2 2l7 5-7 5z", play: "M3 1.5l9.5 5.5L3 12.5z", pause: "M2.5 2h3.2v10H2.5zM8.3 2h3.2v10H8.3z",
  }[name];
  return NR.svg("svg", { viewBox: "0 0 14 14", width: 13, height: 13, "aria-hidden": "true", style: "vertical-align:-2px" }, [NR.svg("path", { d, fill: "currentColor" })]);
};

/** Pretty names for well-known metric columns. */
NR.metricTitle = function (col) {
  const known = {
    return: "Episode return", length: "Episode length", success: "Success rate", loss: "Loss",
    epsilon: "Exploration ε", lr: "Learning rate", wall_time: "Wall time (s)", global_step: "Global step",
    episode: "Episode", automaton_state: "Automaton state reached", automata: "Automaton state (episode end)",
    wall_time_s: "Wall time (s)", terminated: "Terminated (not timed out)", success_rate: "Success rate (greedy eval)",
    mean_return: "Mean return (greedy eval)", mean_length: "Mean length (greedy eval)", collision: "Collision rate",
  };
  const goal = /^automata\[(\d+)\]$/.exec(col);
  if (goal) return `Automaton state of goal ${goal[1]} (episode end)`;
  return known[col] || col.replace(/_/g, " ").replace(/^./, (c) => c.toUpperCase());
};
