/* navrl report: the episode replay player.
 *
 * Draws a recorded episode on a canvas: the scene (grid cells and walls, or wall segments
 * and circular obstacles), its named places (a mission map's regions: translucent discs and
 * polygons with their names, in the colours of `navrl render`; filled more strongly while the
 * robot is inside), the robot's trail up to the current step, label events (beeps) numbered
 * in order (on a map with places: each place entered), the target (not in a mission), laser
 * beams and moving obstacles from the step's snapshot, and the
 * robot with its heading. When the steps carry automaton states, the trail is coloured by the
 * first goal's state (the palette of `navrl render`'s trajectory pictures), each change of
 * state is marked on the path with the new state, and a legend lists the states so far with
 * the current one ringed. Controls: play/pause, step, scrub, speed, episode picker; keys:
 * space, ← →, Home/End. The automaton graphs highlight each goal's state at the step. The
 * drawn robot position, the drawn places and the states are mirrored in data-* attributes
 * (canvas data-robot-x/y, data-regions, data-states, data-trail; svg data-current) for
 * tests. */
"use strict";

NR.Replay = class {
  constructor(root, episodes, runs) {
    this.episodes = episodes;
    this.runs = runs;
    this.t = 0;
    this.playing = false;
    this.speed = 1;
    this.baseRate = 10; // steps per second at 1×
    const top = NR.el("div", { class: "replay-top" });
    if (episodes.length > 1) {
      this.picker = NR.el("select", { "aria-label": "episode", id: "episode-picker", onchange: (e) => this.setEpisode(Number(e.target.value)) },
        episodes.map((ep, i) => NR.el("option", { value: i, text: this.episodeLabel(ep) })));
      top.appendChild(NR.el("label", { class: "toolbar" }, ["episode", this.picker]));
    }
    this.headline = NR.el("div", { class: "note" });
    top.appendChild(this.headline);
    root.appendChild(top);

    this.canvas = NR.el("canvas", { class: "map", id: "replay-canvas", "aria-label": "episode replay" });
    this.strip = NR.el("canvas", { class: "strip", title: "return so far; click to jump" });
    const btn = (icon, title, f, cls) => NR.el("button", { type: "button", title, "aria-label": title, class: cls, onclick: f }, [NR.icon(icon)]);
    this.playBtn = btn("play", "play / pause (space)", () => this.toggle(), "primary");
    this.playBtn.append(" play");
    this.playBtn.id = "replay-play";
    this.scrub = NR.el("input", { type: "range", min: 0, max: 0, value: 0, step: 1, "aria-label": "step", id: "replay-scrub",
      oninput: (e) => { this.pause(); this.setStep(Number(e.target.value)); } });
    this.time = NR.el("span", { class: "time" });
    const speeds = [0.25, 0.5, 1, 2, 4, 8, 16];
    this.speedSel = NR.el("select", { "aria-label": "speed", id: "replay-speed", onchange: (e) => { this.speed = Number(e.target.value); } },
      speeds.map((s) => NR.el("option", { value: s, text: `${s}×`, selected: s === 1 })));
    const controls = NR.el("div", { class: "controls" }, [
      btn("first", "first step (Home)", () => { this.pause(); this.setStep(0); }),
      btn("prev", "previous step (←)", () => { this.pause(); this.setStep(this.t - 1); }),
      this.playBtn,
      btn("next", "next step (→)", () => { this.pause(); this.setStep(this.t + 1); }),
      btn("last", "last step (End)", () => { this.pause(); this.setStep(this.T - 1); }),
      this.scrub, this.time, this.speedSel,
    ]);
    const stage = NR.el("div", { class: "stage" }, [this.canvas, this.strip, controls]);
    this.stepBox = NR.el("dl", { class: "kv" });
    this.eventsBox = NR.el("ol", { class: "events" });
    this.autoBox = NR.el("div", {});
    this.autoSection = NR.el("div", { class: "box" }, [NR.el("h3", { text: "Automata" }), this.autoBox]);
    this.eventsSection = NR.el("div", { class: "box" }, [NR.el("h3", { text: "Events (labels, in order)" }), this.eventsBox]);
    const panel = NR.el("div", { class: "panel" }, [
      this.autoSection, NR.el("div", { class: "box" }, [NR.el("h3", { text: "Step" }), this.stepBox]), this.eventsSection]);
    root.appendChild(NR.el("div", { class: "replay-body" }, [stage, panel]));

    let scrubbing = false;
    const stripJump = (e) => {
      const r = this.strip.getBoundingClientRect();
      this.pause();
      this.setStep(Math.round((e.clientX - r.left) / r.width * (this.T - 1)));
    };
    this.strip.addEventListener("mousedown", (e) => { scrubbing = true; stripJump(e); });
    this.strip.addEventListener("mousemove", (e) => { if (scrubbing) stripJump(e); });
    window.addEventListener("mouseup", () => { scrubbing = false; });
    document.addEventListener("keydown", (e) => {
      const tag = (e.target && e.target.tagName) || "";
      if (tag === "INPUT" || tag === "SELECT" || tag === "TEXTAREA" || e.ctrlKey || e.metaKey || e.altKey) return;
      if (e.key === " ") { e.preventDefault(); this.toggle(); }
      else if (e.key === "ArrowRight") { this.pause(); this.setStep(this.t + 1); }
      else if (e.key === "ArrowLeft") { this.pause(); this.setStep(this.t - 1); }
      else if (e.key === "Home") { this.pause(); this.setStep(0); }
      else if (e.key === "End") { this.pause(); this.setStep(this.T - 1); }
    });
    window.addEventListener("resize", () => this.draw());
    this.setEpisode(0);
  }

  episodeLabel(ep) {
    const run = this.runs[ep.run].name;
    const ok = ep.success === true ? "✓" : ep.success === false ? "✗" : "";
    return `${this.runs.length > 1 ? run + " · " : ""}episode ${ep.index + 1} · ${ep.pose.length - 1} steps · return ${NR.fmt(ep.ret)} ${ok}`;
  }

  setEpisode(i) {
    this.pause();
    this.ep = this.episodes[i];
    const ep = this.ep;
    this.T = ep.pose.length;
    this.scrub.max = this.T - 1;
    // Cumulative return and the label events of the whole episode, once.
    this.cum = [];
    let acc = 0;
    for (const r of ep.reward) { acc += r || 0; this.cum.push(acc); }
    // On a map with places a label holds while the robot stays inside: an event is a label
    // becoming true. Elsewhere (beeps) every step a label holds is one.
    this.events = [];
    const edges = (ep.scene.regions || []).length > 0;
    ep.labels.forEach((ls, t) => {
      const fresh = edges && t > 0 ? ls.filter((k) => !ep.labels[t - 1].includes(k)) : ls;
      if (fresh.length) this.events.push({ t, names: fresh.map((k) => ep.propositions[k] || `p${k}`) });
    });
    const s = ep.scene;
    this.regionColor = new Map((s.regions || []).map((r) => [r.name, r.color]));
    const bits = [`${s.env || "environment"}`, `${this.T - 1} steps`, `return ${NR.fmt(ep.ret)}`];
    if (ep.success !== null && ep.success !== undefined) bits.push(ep.success ? "success" : "failure");
    if (ep.seed !== null && ep.seed !== undefined) bits.push(`seed ${ep.seed}`);
    this.headline.textContent = bits.join(" · ");
    this.eventsSection.style.display = this.events.length || ep.propositions.length ? "" : "none";
    // automata of this run
    this.views = [];
    this.autoBox.replaceChildren();
    const autos = this.runs[ep.run].automata;
    const goals = ep.automata[0] ? ep.automata[0].length : 0;
    if (autos && autos.length) autos.forEach((a, g) => this.views.push(new NR.AutomatonView(this.autoBox, a, g)));
    else if (goals) this.autoBox.appendChild(NR.el("p", { class: "note", text: "no automata.json in this run: states are shown as numbers" }));
    this.autoSection.style.display = goals || (autos && autos.length) ? "" : "none";
    this.setStep(0);
  }

  setStep(t) {
    this.t = Math.max(0, Math.min(this.T - 1, t | 0));
    this.scrub.value = this.t;
    this.time.textContent = `${this.t} / ${this.T - 1}`;
    this.draw();
    this.updatePanel();
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }
  play() {
    if (this.t >= this.T - 1) this.setStep(0);
    this.playing = true;
    this.playBtn.replaceChildren(NR.icon("pause"), " pause");
    this.playBtn.setAttribute("aria-pressed", "true");
    let last = performance.now(), acc = 0;
    const tick = (now) => {
      if (!this.playing) return;
      acc += (now - last) / 1000 * this.baseRate * this.speed;
      last = now;
      const k = Math.floor(acc);
      if (k > 0) { acc -= k; this.setStep(this.t + k); }
      if (this.t >= this.T - 1) { this.pause(); return; }
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }
  pause() {
    this.playing = false;
    this.playBtn.replaceChildren(NR.icon("play"), " play");
    this.playBtn.setAttribute("aria-pressed", "false");
  }

  updatePanel() {
    const ep = this.ep, t = this.t;
    const a = ep.action[t];
    const action = a === null || a === undefined ? "— (reset)" : Array.isArray(a) ? `[${a.map((v) => NR.fmt(v)).join(", ")}]` : `#${a}`;
    const labels = ep.labels[t].map((k) => ep.propositions[k] || `p${k}`);
    const kv = [["step", `${t} of ${this.T - 1}`], ["action", action], ["reward", NR.fmt(ep.reward[t])], ["return so far", NR.fmt(this.cum[t])]];
    const p = ep.pose[t];
    kv.push(["pose", `x ${p[0].toFixed(2)}, y ${p[1].toFixed(2)}, θ ${(p[2] * 180 / Math.PI).toFixed(0)}°`]);
    const items = [];
    for (const [k, v] of kv) items.push(NR.el("dt", { text: k }), NR.el("dd", { text: v }));
    items.push(NR.el("dt", { text: "labels" }), NR.el("dd", {}, labels.length ? labels.map((l) => NR.el("span", { class: "chip" }, [NR.el("span", { class: "swatch", style: `background:${this.labelColor(l)}` }), l])) : ["∅"]));
    const states = ep.automata[t] || [];
    const autos = this.runs[ep.run].automata || [];
    if (states.length) {
      items.push(NR.el("dt", { text: "automata" }), NR.el("dd", { id: "replay-states", "data-states": states.join(",") }, states.map((q, g) => {
        const au = autos[g];
        const acc = au && au.accepting.includes(q);
        const chip = NR.el("span", { class: `chip${acc ? " ok" : ""}` }, `${au ? au.name : "goal " + g}: q${q}${acc ? " ✓" : ""}`);
        if (g === 0 && ep.state_colors) chip.prepend(NR.el("span", { class: "swatch", style: `background:${this.stateColor(q)}` }));
        return chip;
      })));
    }
    this.stepBox.replaceChildren(...items);
    // events list, numbered, the current one bold
    this.eventsBox.replaceChildren(...(this.events.length ? this.events.map((e) => NR.el("li", { class: e.t > t ? "future" : e.t === t ? "now" : "" }, [
      ...e.names.map((n) => NR.el("span", { class: "swatch", style: `background:${this.labelColor(n)}` })), `${e.names.join(", ")} `, NR.el("span", { class: "note", text: `step ${e.t}` })])) : [NR.el("li", { class: "future", text: "no label was true in this episode" })]));
    // automaton highlight
    this.views.forEach((v, g) => {
      const q = states[g];
      const prev = t > 0 ? ep.automata[t - 1][g] : null;
      const visited = new Set();
      for (let k = 0; k <= t; k++) visited.add(ep.automata[k][g]);
      v.highlight(q, prev, visited);
    });
  }

  /** The colour of a label: its place's colour on a map with places, else by name. */
  labelColor(name) { return (this.regionColor && this.regionColor.get(name)) || NR.colorOf(name, "#c7d2fe"); }
  /** The colour of the first goal's automaton state `q` (the page data's palette). */
  stateColor(q) { const p = this.ep.state_colors || NR.palette; return p[q % p.length]; }

  draw() {
    const ep = this.ep, s = ep.scene;
    const [minx, miny, maxx, maxy] = s.bounds;
    const bw = maxx - minx, bh = maxy - miny;
    const cssW = Math.max(200, this.canvas.clientWidth || this.canvas.parentElement.clientWidth || 700);
    const m = 18;
    const cssH = Math.min(620, Math.max(220, (cssW - 2 * m) * bh / bw + 2 * m));
    const { ctx, w, h } = NR.fitCanvas(this.canvas, cssH);
    const scale = Math.min((w - 2 * m) / bw, (h - 2 * m) / bh);
    const ox = (w - bw * scale) / 2, oy = (h - bh * scale) / 2;
    const X = (x) => ox + (x - minx) * scale;
    const Y = (y) => (s.y_down ? oy + (y - miny) * scale : oy + (maxy - y) * scale);
    // Headings are counter-clockwise on screen in both conventions (see the crate docs).
    const dir = (th) => [Math.cos(th), -Math.sin(th)];
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = "#fff";
    ctx.fillRect(X(minx), Math.min(Y(miny), Y(maxy)), bw * scale, bh * scale);
    const grid = s.cells.length > 0 || s.env === "sapientino";
    if (grid) {
      ctx.strokeStyle = "#edf0f6"; ctx.lineWidth = 1;
      for (let x = Math.ceil(minx - 0.5) + 0.5; x < maxx; x += 1) { ctx.beginPath(); ctx.moveTo(X(x), Y(miny)); ctx.lineTo(X(x), Y(maxy)); ctx.stroke(); }
      for (let y = Math.ceil(miny - 0.5) + 0.5; y < maxy; y += 1) { ctx.beginPath(); ctx.moveTo(X(minx), Y(y)); ctx.lineTo(X(maxx), Y(y)); ctx.stroke(); }
    }
    // cells
    const beepsAt = new Map();
    for (const e of this.events) if (e.t <= this.t) for (const n of e.names) beepsAt.set(n, (beepsAt.get(n) || 0) + 1);
    for (const c of s.cells) {
      const x = X(c.col - 0.5), y = Math.min(Y(c.row - 0.5), Y(c.row + 0.5));
      const pad = c.kind === "wall" ? 0 : Math.max(1.5, scale * 0.04);
      ctx.fillStyle = NR.colorOf(c.kind);
      ctx.globalAlpha = c.kind === "wall" ? 1 : 0.88;
      NR.roundRect(ctx, x + pad, y + pad, scale - 2 * pad, scale - 2 * pad, c.kind === "wall" ? 2 : Math.min(10, scale * 0.12));
      ctx.fill();
      ctx.globalAlpha = 1;
      if (c.kind === "wall") {
        ctx.strokeStyle = "rgba(255,255,255,0.10)"; ctx.lineWidth = 2;
        ctx.save(); ctx.beginPath(); ctx.rect(x, y, scale, scale); ctx.clip();
        for (let k = -scale; k < scale; k += 10) { ctx.beginPath(); ctx.moveTo(x + k, y + scale); ctx.lineTo(x + k + scale, y); ctx.stroke(); }
        ctx.restore();
      } else if (scale > 36) {
        ctx.fillStyle = "rgba(15,23,42,0.55)";
        ctx.font = `600 ${Math.round(Math.min(13, scale * 0.16))}px system-ui, 'DejaVu Sans', sans-serif`;
        ctx.textAlign = "center"; ctx.textBaseline = "bottom";
        const n = beepsAt.get(c.kind);
        ctx.fillText(c.kind + (n ? ` ♪${n > 1 ? "×" + n : ""}` : ""), x + scale / 2, y + scale - pad - 3);
      }
    }
    // static obstacles
    ctx.strokeStyle = "#334155"; ctx.lineWidth = Math.max(2, scale * 0.03); ctx.lineCap = "round";
    for (const g of s.segments) { ctx.beginPath(); ctx.moveTo(X(g[0]), Y(g[1])); ctx.lineTo(X(g[2]), Y(g[3])); ctx.stroke(); }
    for (const c of s.circles) {
      ctx.beginPath(); ctx.arc(X(c[0]), Y(c[1]), c[2] * scale, 0, 2 * Math.PI);
      ctx.fillStyle = "#cbd5e1"; ctx.fill(); ctx.lineWidth = 1.5; ctx.strokeStyle = "#64748b"; ctx.stroke();
    }
    // named places, under everything that moves; stronger while the robot is inside
    const here = new Set(ep.labels[this.t].map((k) => ep.propositions[k]));
    const drawnRegions = [];
    for (const r of s.regions || []) {
      let cx, cy;
      ctx.beginPath();
      if (r.circle) {
        ctx.arc(X(r.circle[0]), Y(r.circle[1]), r.circle[2] * scale, 0, 2 * Math.PI);
        [cx, cy] = r.circle;
      } else if (r.points && r.points.length >= 3) {
        r.points.forEach((q, k) => (k ? ctx.lineTo(X(q[0]), Y(q[1])) : ctx.moveTo(X(q[0]), Y(q[1]))));
        ctx.closePath();
        cx = r.points.reduce((a, q) => a + q[0], 0) / r.points.length;
        cy = r.points.reduce((a, q) => a + q[1], 0) / r.points.length;
      } else continue;
      const col = r.color || "#3caa5a", inside = here.has(r.name);
      ctx.fillStyle = NR.alpha(col, inside ? 0.45 : 0.22); ctx.fill();
      ctx.strokeStyle = NR.alpha(col, 0.8); ctx.lineWidth = inside ? 2.5 : 1.2; ctx.stroke();
      ctx.fillStyle = "#141414"; ctx.font = `${inside ? 700 : 600} 12px system-ui, 'DejaVu Sans', sans-serif`;
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(r.name, X(cx), Y(cy));
      drawnRegions.push({ name: r.name, x: Number(X(cx).toFixed(2)), y: Number(Y(cy).toFixed(2)), inside });
    }
    this.canvas.dataset.regions = JSON.stringify(drawnRegions);
    const snap = ep.snap ? ep.snap[this.t] : null;
    const p = ep.pose[this.t];
    const states = ep.automata.map((a) => (a.length ? a[0] : null));
    const byState = states[0] !== null && states[0] !== undefined;
    const rx = X(p[0]), ry = Y(p[1]);
    const rr = Math.max(5, (s.robot_radius || 0.2) * scale);
    // target (a mission on a map with places has none: the world's sampled one is unused)
    const mission = byState && (s.regions || []).length > 0;
    if (snap && snap.target && !mission) {
      const tx = X(snap.target[0]), ty = Y(snap.target[1]);
      const tr = Math.max(7, 0.18 * scale);
      for (const [k, col] of [[1, "#fecaca"], [0.66, "#ef4444"], [0.33, "#fff"]]) { ctx.beginPath(); ctx.arc(tx, ty, tr * k, 0, 2 * Math.PI); ctx.fillStyle = col; ctx.fill(); }
      ctx.beginPath(); ctx.arc(tx, ty, tr * 0.12, 0, 2 * Math.PI); ctx.fillStyle = "#b91c1c"; ctx.fill();
    }
    // moving obstacles
    if (snap && snap.moving) for (const c of snap.moving) {
      ctx.beginPath(); ctx.arc(X(c[0]), Y(c[1]), c[2] * scale, 0, 2 * Math.PI);
      ctx.fillStyle = "rgba(249,115,22,0.35)"; ctx.fill(); ctx.strokeStyle = "#ea580c"; ctx.lineWidth = 1.5; ctx.stroke();
    }
    // trail: by the first goal's automaton state when the steps carry one
    const runs = [];
    if (byState) for (let k = 0; k <= this.t; k++) {
      if (runs.length && runs[runs.length - 1][0] === states[k]) runs[runs.length - 1][2] = k;
      else runs.push([states[k], k, k]);
    }
    this.canvas.dataset.trail = JSON.stringify(runs);
    this.canvas.dataset.states = (ep.automata[this.t] || []).join(",");
    if (byState && this.t > 0) {
      ctx.lineJoin = "round"; ctx.lineCap = "round"; ctx.lineWidth = Math.max(2.5, rr * 0.3);
      // each run of one state, joined to the next run's first pose (as `navrl render` draws it)
      for (const [q, a, b] of runs) {
        const end = Math.min(b + 1, this.t);
        if (end <= a) continue;
        ctx.strokeStyle = NR.alpha(this.stateColor(q), 0.9);
        ctx.beginPath(); ctx.moveTo(X(ep.pose[a][0]), Y(ep.pose[a][1]));
        for (let k = a + 1; k <= end; k++) ctx.lineTo(X(ep.pose[k][0]), Y(ep.pose[k][1]));
        ctx.stroke();
      }
      // where the state changed: a ringed dot and the new state
      for (const [q, a] of runs.slice(1)) {
        const mx = X(ep.pose[a][0]), my = Y(ep.pose[a][1]);
        ctx.beginPath(); ctx.arc(mx, my, 5, 0, 2 * Math.PI); ctx.fillStyle = "#fff"; ctx.fill();
        ctx.lineWidth = 2.5; ctx.strokeStyle = this.stateColor(q); ctx.stroke();
        ctx.fillStyle = "#111827"; ctx.font = "bold 11px system-ui, 'DejaVu Sans', sans-serif"; ctx.textAlign = "left"; ctx.textBaseline = "bottom";
        ctx.fillText(`q${q}`, mx + 6, my - 4);
      }
    } else if (this.t > 0) {
      ctx.lineJoin = "round"; ctx.lineCap = "round";
      ctx.strokeStyle = "rgba(79,70,229,0.55)"; ctx.lineWidth = Math.max(2, rr * 0.28);
      ctx.beginPath(); ctx.moveTo(X(ep.pose[0][0]), Y(ep.pose[0][1]));
      for (let k = 1; k <= this.t; k++) ctx.lineTo(X(ep.pose[k][0]), Y(ep.pose[k][1]));
      ctx.stroke();
      if (this.T < 1500) {
        ctx.fillStyle = "rgba(79,70,229,0.35)";
        for (let k = 0; k <= this.t; k++) { ctx.beginPath(); ctx.arc(X(ep.pose[k][0]), Y(ep.pose[k][1]), Math.max(1.3, rr * 0.1), 0, 2 * Math.PI); ctx.fill(); }
      }
    }
    // laser beams
    // beams: explicit (angle, range) pairs, or ranges of the scene's beam angles
    const beams = !snap ? [] : (snap.beams || []).concat((snap.ranges || []).map((r, i) => [(s.beam_angles || [])[i], r]).filter((b) => b[0] !== undefined));
    if (beams.length) {
      ctx.lineWidth = 1;
      for (const [a, range] of beams) {
        const [dx, dy] = dir(p[2] + a);
        const ex = rx + dx * range * scale, ey = ry + dy * range * scale;
        ctx.strokeStyle = "rgba(220,38,38,0.28)";
        ctx.beginPath(); ctx.moveTo(rx, ry); ctx.lineTo(ex, ey); ctx.stroke();
        ctx.fillStyle = "rgba(220,38,38,0.85)";
        ctx.beginPath(); ctx.arc(ex, ey, 2.2, 0, 2 * Math.PI); ctx.fill();
      }
    }
    // label events (beeps), numbered in order
    let k = 0;
    for (const e of this.events) {
      if (e.t > this.t) break;
      k++;
      const q = ep.pose[e.t];
      const ex = X(q[0]), ey = Y(q[1]);
      const col = NR.colorOf(e.names[0], "#6366f1");
      ctx.beginPath(); ctx.arc(ex, ey, rr * 1.25, 0, 2 * Math.PI);
      ctx.strokeStyle = col; ctx.lineWidth = 2.5; ctx.setLineDash([4, 3]); ctx.stroke(); ctx.setLineDash([]);
      const bx = ex + rr * 0.95, by = ey - rr * 0.95;
      ctx.beginPath(); ctx.arc(bx, by, 8.5, 0, 2 * Math.PI); ctx.fillStyle = "#111827"; ctx.fill();
      ctx.lineWidth = 1.5; ctx.strokeStyle = col; ctx.stroke();
      ctx.fillStyle = "#fff"; ctx.font = "bold 10px system-ui, 'DejaVu Sans', sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(String(k), bx, by + 0.5);
    }
    // the trail's legend, in a corner clear of cells, places and the robot
    if (byState) {
      const avoid = s.cells.map((c) => [X(c.col), Y(c.row)]).concat(drawnRegions.map((r) => [r.x, r.y]), [[rx, ry]]);
      this.drawStateLegend(ctx, runs, states[this.t], [X(minx), Math.min(Y(miny), Y(maxy)), X(maxx), Math.max(Y(miny), Y(maxy))], avoid);
    }
    // the robot
    const [hx, hy] = dir(p[2]);
    ctx.beginPath(); ctx.arc(rx, ry, rr, 0, 2 * Math.PI);
    ctx.fillStyle = "#1e40af"; ctx.shadowColor = "rgba(30,64,175,0.35)"; ctx.shadowBlur = 8; ctx.fill(); ctx.shadowBlur = 0;
    ctx.lineWidth = 2; ctx.strokeStyle = "#fff"; ctx.stroke();
    // a chevron pointing along the heading: tip, back corners, and a notch
    const at = (f, s) => [rx + hx * rr * f - hy * rr * s, ry + hy * rr * f + hx * rr * s];
    ctx.beginPath();
    ctx.moveTo(...at(0.82, 0));
    ctx.lineTo(...at(-0.5, 0.55));
    ctx.lineTo(...at(-0.18, 0));
    ctx.lineTo(...at(-0.5, -0.55));
    ctx.closePath(); ctx.fillStyle = "#fff"; ctx.fill();
    if (ep.labels[this.t].length) {
      ctx.beginPath(); ctx.arc(rx, ry, rr * 1.6, 0, 2 * Math.PI);
      ctx.strokeStyle = NR.alpha(NR.colorOf(ep.propositions[ep.labels[this.t][0]], "#6366f1"), 0.9); ctx.lineWidth = 3; ctx.stroke();
    }
    this.canvas.dataset.robotX = rx.toFixed(2);
    this.canvas.dataset.robotY = ry.toFixed(2);
    this.canvas.dataset.step = this.t;
    this.drawStrip();
  }

  /** The legend of the trail's colours: the states visited so far, the current one ringed. */
  drawStateLegend(ctx, runs, current, box, avoid) {
    const seen = [];
    for (const [q] of runs) if (!seen.includes(q)) seen.push(q);
    const au = (this.runs[this.ep.run].automata || [])[0];
    ctx.font = "12px system-ui, 'DejaVu Sans', sans-serif";
    const label = (q) => `automaton state ${q}${au && au.accepting.includes(q) ? " ✓" : ""}${q === current ? " (now)" : ""}`;
    const bw = 40 + Math.max(...seen.map((q) => ctx.measureText(label(q)).width)), lh = 18, bh = lh * seen.length + 8;
    const corners = [[box[2] - bw - 8, box[1] + 8], [box[0] + 8, box[1] + 8], [box[2] - bw - 8, box[3] - bh - 8], [box[0] + 8, box[3] - bh - 8]];
    const clear = ([x, y]) => !avoid.some(([ax, ay]) => ax > x - 30 && ax < x + bw + 30 && ay > y - 30 && ay < y + bh + 30);
    const [x0, y0] = corners.find(clear) || corners[0];
    ctx.fillStyle = "rgba(255,255,255,0.88)"; ctx.fillRect(x0, y0, bw, bh);
    ctx.strokeStyle = "#111827"; ctx.lineWidth = 1; ctx.strokeRect(x0 + 0.5, y0 + 0.5, bw, bh);
    seen.forEach((q, i) => {
      const y = y0 + 4 + lh * i + lh / 2;
      ctx.strokeStyle = this.stateColor(q); ctx.lineWidth = 3;
      ctx.beginPath(); ctx.moveTo(x0 + 8, y); ctx.lineTo(x0 + 24, y); ctx.stroke();
      if (q === current) { ctx.beginPath(); ctx.arc(x0 + 16, y, 6, 0, 2 * Math.PI); ctx.lineWidth = 1.5; ctx.strokeStyle = "#111827"; ctx.stroke(); }
      ctx.fillStyle = "#111827"; ctx.textAlign = "left"; ctx.textBaseline = "middle";
      ctx.font = `${q === current ? "bold " : ""}12px system-ui, 'DejaVu Sans', sans-serif`;
      ctx.fillText(label(q), x0 + 30, y);
    });
    this.canvas.dataset.legend = seen.join(",");
  }

  drawStrip() {
    const { ctx, w, h } = NR.fitCanvas(this.strip, 54);
    ctx.clearRect(0, 0, w, h);
    const c = this.cum, n = c.length;
    let lo = Math.min(0, ...c), hi = Math.max(0, ...c);
    if (hi === lo) hi = lo + 1;
    const X = (t) => 8 + t / Math.max(1, n - 1) * (w - 16);
    const Y = (v) => 6 + (1 - (v - lo) / (hi - lo)) * (h - 14);
    ctx.strokeStyle = "#e5e7eb"; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(8, Y(0) + 0.5); ctx.lineTo(w - 8, Y(0) + 0.5); ctx.stroke();
    ctx.fillStyle = "rgba(79,70,229,0.10)"; ctx.strokeStyle = "#6366f1"; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.moveTo(X(0), Y(0));
    for (let t = 0; t < n; t++) ctx.lineTo(X(t), Y(c[t]));
    ctx.lineTo(X(n - 1), Y(0)); ctx.closePath(); ctx.fill();
    ctx.beginPath(); for (let t = 0; t < n; t++) (t ? ctx.lineTo(X(t), Y(c[t])) : ctx.moveTo(X(t), Y(c[t]))); ctx.stroke();
    for (const e of this.events) { ctx.fillStyle = NR.colorOf(e.names[0], "#6366f1"); ctx.fillRect(X(e.t) - 1.5, h - 7, 3, 6); }
    const x = X(this.t);
    ctx.strokeStyle = "#111827"; ctx.lineWidth = 1.5; ctx.beginPath(); ctx.moveTo(x, 2); ctx.lineTo(x, h - 2); ctx.stroke();
    ctx.fillStyle = "#475467"; ctx.font = "11px system-ui, 'DejaVu Sans', sans-serif"; ctx.textBaseline = "top";
    ctx.textAlign = x > w - 120 ? "right" : "left";
    ctx.fillText(`return so far ${NR.fmt(c[this.t])}`, x + (x > w - 120 ? -6 : 6), 4);
  }
};

/** A rounded rectangle path (canvas roundRect is recent). */
NR.roundRect = function (ctx, x, y, w, h, r) {
  ctx.beginPath();
  ctx.moveTo(x + r, y);
  ctx.arcTo(x + w, y, x + w, y + h, r);
  ctx.arcTo(x + w, y + h, x, y + h, r);
  ctx.arcTo(x, y + h, x, y, r);
  ctx.arcTo(x, y, x + w, y, r);
  ctx.closePath();
};
