/* navrl report: an automaton (DFA) drawn as an SVG graph.
 *
 * Layout: layered. A state's layer is its breadth-first distance from the initial state
 * (unreachable states go last); layers are columns left to right, states in a column in
 * discovery order. Edges to the next column are straight; others, and pairs of opposite
 * edges, are arcs; self-loops sit above their state. Guards are printed on the edges (cut
 * at 26 characters, in full in the tooltip). Readable to a few dozen states. */
"use strict";

NR.AutomatonView = class {
  constructor(container, automaton, goalIndex) {
    this.a = automaton;
    this.goal = goalIndex;
    const n = automaton.states;
    const out = Array.from({ length: n }, () => []);
    for (const e of automaton.edges) if (e.from !== e.to) out[e.from].push(e.to);
    // breadth-first layers from the initial state
    const layer = new Array(n).fill(-1);
    const order = [];
    layer[automaton.initial] = 0;
    const queue = [automaton.initial];
    while (queue.length) {
      const s = queue.shift();
      order.push(s);
      for (const t of out[s]) if (layer[t] < 0) { layer[t] = layer[s] + 1; queue.push(t); }
    }
    const maxLayer = Math.max(0, ...layer);
    for (let s = 0; s < n; s++) if (layer[s] < 0) { layer[s] = maxLayer + 1; order.push(s); }
    const columns = [];
    for (const s of order) (columns[layer[s]] = columns[layer[s]] || []).push(s);
    // A sink: not accepting, every outgoing edge a self-loop.
    this.sink = new Array(n).fill(false);
    for (let s = 0; s < n; s++) this.sink[s] = automaton.sinks && automaton.sinks.length ? automaton.sinks.includes(s) : !automaton.accepting.includes(s) && out[s].length === 0 && s !== automaton.initial;
    const dx = 112, dy = 88, r = 19;
    const tallest = Math.max(...columns.map((c) => c.length));
    const pos = new Array(n);
    columns.forEach((col, L) => col.forEach((s, k) => {
      pos[s] = { x: 54 + L * dx, y: 80 + (k - (col.length - 1) / 2) * dy + (tallest - 1) * dy / 2 };
    }));
    const width = 54 + (columns.length - 1) * dx + 40;
    const height = 80 + (tallest - 1) * dy + 40;
    this.pos = pos;
    const svg = NR.svg("svg", { viewBox: `0 0 ${width} ${height}`, "data-goal": goalIndex, role: "img", "aria-label": `automaton of ${automaton.name}` });
    svg.style.maxHeight = Math.max(150, height * 1.15) + "px";
    const id = `arrow-${goalIndex}-${Math.random().toString(36).slice(2, 8)}`;
    svg.appendChild(NR.svg("defs", {}, [
      NR.svg("marker", { id, viewBox: "0 0 10 10", refX: 9, refY: 5, markerWidth: 7, markerHeight: 7, orient: "auto-start-reverse" }, [NR.svg("path", { d: "M0,0 L10,5 L0,10 z", fill: "#aab0c2" })]),
      NR.svg("marker", { id: id + "-on", viewBox: "0 0 10 10", refX: 9, refY: 5, markerWidth: 6, markerHeight: 6, orient: "auto-start-reverse" }, [NR.svg("path", { d: "M0,0 L10,5 L0,10 z", fill: "#4f46e5" })]),
    ]));
    this.edgeEls = new Map();
    const pairs = new Set(automaton.edges.map((e) => `${e.from}>${e.to}`));
    const cut = (g) => (g.length > 26 ? g.slice(0, 25) + "…" : g);
    for (const e of automaton.edges) {
      const p = pos[e.from], q = pos[e.to];
      let d, lx, ly;
      if (e.from === e.to) {
        d = `M${p.x - 9},${p.y - r + 2} C${p.x - 30},${p.y - r - 42} ${p.x + 30},${p.y - r - 42} ${p.x + 9},${p.y - r + 2}`;
        lx = p.x; ly = p.y - r - 38;
      } else {
        const vx = q.x - p.x, vy = q.y - p.y, len = Math.hypot(vx, vy) || 1;
        const ux = vx / len, uy = vy / len;
        const both = pairs.has(`${e.to}>${e.from}`);
        const adjacent = layer[e.to] === layer[e.from] + 1;
        let bend = both ? 26 : adjacent ? 0 : 46 + 10 * Math.abs(layer[e.to] - layer[e.from]);
        if (!adjacent && !both && layer[e.to] < layer[e.from]) bend = -bend;
        // normal (left of the direction of travel), so opposite edges bend apart
        const nx = uy, ny = -ux;
        const sx = p.x + ux * r, sy = p.y + uy * r, tx = q.x - ux * (r + 1), ty = q.y - uy * (r + 1);
        const cx = (sx + tx) / 2 + nx * bend * 2, cy = (sy + ty) / 2 + ny * bend * 2;
        d = bend === 0 ? `M${sx},${sy} L${tx},${ty}` : `M${sx},${sy} Q${cx},${cy} ${tx},${ty}`;
        lx = bend === 0 ? (sx + tx) / 2 : (sx + tx) / 4 + cx / 2;
        ly = (bend === 0 ? (sy + ty) / 2 - 8 : (sy + ty) / 4 + cy / 2 - 4);
      }
      const path = NR.svg("path", { d, "marker-end": `url(#${id})` });
      const g = NR.svg("g", { class: "edge", "data-from": e.from, "data-to": e.to }, [
        NR.svg("title", { text: `q${e.from} → q${e.to}: ${e.guard}${e.raw && e.raw !== e.guard ? `\n(as written: ${e.raw})` : ""}` }), path,
        NR.svg("text", { x: lx, y: ly, text: cut(e.guard) })]);
      g.dataset.marker = id;
      this.edgeEls.set(`${e.from}>${e.to}`, g);
      svg.appendChild(g);
    }
    // the initial arrow
    const p0 = pos[automaton.initial];
    svg.appendChild(NR.svg("g", { class: "edge" }, [NR.svg("path", { d: `M${p0.x - r - 30},${p0.y} L${p0.x - r - 1},${p0.y}`, "marker-end": `url(#${id})` })]));
    this.nodeEls = [];
    for (let s = 0; s < n; s++) {
      const p = pos[s];
      const acc = automaton.accepting.includes(s);
      const kids = [NR.svg("title", { text: `state ${s}${acc ? " (accepting)" : ""}${this.sink[s] ? " (sink)" : ""}${s === automaton.initial ? " (initial)" : ""}` }),
        NR.svg("circle", { class: "outer", cx: p.x, cy: p.y, r })];
      if (acc) kids.push(NR.svg("circle", { cx: p.x, cy: p.y, r: r - 4, fill: "none" }));
      kids.push(NR.svg("text", { x: p.x, y: p.y, text: `q${s}` }));
      const g = NR.svg("g", { class: `node${acc ? " accepting" : ""}${this.sink[s] ? " sink" : ""}`, "data-state": s }, kids);
      this.nodeEls.push(g);
      svg.appendChild(g);
    }
    this.svg = svg;
    const head = NR.el("div", { class: "formula" }, [NR.el("b", { text: automaton.name }), automaton.formula ? "  " + automaton.formula : ""]);
    this.root = NR.el("div", { class: "automaton", "data-goal": goalIndex }, [head, svg]);
    container.appendChild(this.root);
  }

  /** Highlights `state`, the states in `visited`, and the edge `prev -> state` if taken. */
  highlight(state, prev, visited) {
    this.nodeEls.forEach((g, s) => {
      g.classList.toggle("current", s === state);
      g.classList.toggle("visited", visited.has(s) && s !== state);
    });
    for (const [k, g] of this.edgeEls) {
      const on = prev !== null && k === `${prev}>${state}`;
      g.classList.toggle("taken", on);
      g.querySelector("path").setAttribute("marker-end", `url(#${g.dataset.marker}${on ? "-on" : ""})`);
    }
    this.svg.setAttribute("data-current", state);
  }
};
