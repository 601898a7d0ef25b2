/* navrl report: the page itself. Reads the embedded data and builds the sections. */
"use strict";

(function () {
  const t0 = performance.now();
  const data = JSON.parse(document.getElementById("navrl-data").textContent);
  const main = document.getElementById("main");
  const nav = document.getElementById("nav");
  const runs = data.runs;
  for (const r of runs) r.eval = r.eval === null ? null : JSON.parse(r.eval);
  const section = (id, title, sub) => {
    const s = NR.el("section", { id, class: "card" }, [NR.el("h2", {}, [title, sub ? NR.el("span", { class: "sub", text: sub }) : null])]);
    main.appendChild(s);
    nav.appendChild(NR.el("a", { href: "#" + id, text: title }));
    return s;
  };

  // --- notes: what is missing or cut
  if (data.notes.length) {
    main.appendChild(NR.el("div", { class: "notes", id: "notes" }, [NR.el("b", { text: "Notes" }), NR.el("ul", {}, data.notes.map((n) => NR.el("li", { text: n })))]));
  }

  // --- summary tiles
  const tiles = NR.el("div", { class: "tiles", id: "summary" });
  const tile = (k, v, s, color) => tiles.appendChild(NR.el("div", { class: "tile" }, [
    NR.el("div", { class: "k" }, [color ? NR.el("span", { class: "run-dot", style: `background:${color}` }) : null, k]),
    NR.el("div", { class: "v", text: v }), s ? NR.el("div", { class: "s", text: s }) : null]));
  runs.forEach((r, i) => {
    const color = runs.length > 1 ? NR.runColor(i) : null;
    const series = data.curves && data.curves.runs.find((c) => c.name === r.name);
    const sub = [];
    if (series && series.x.global_step) {
      const xs = series.x.global_step.filter((v) => v !== null);
      if (xs.length) sub.push(`${NR.fmt(xs[xs.length - 1])} steps`);
    }
    if (r.rows !== null) tile(runs.length > 1 ? `${r.name}: episodes` : "Training episodes", r.rows.toLocaleString("en-US"), sub.join(" · ") || null, color);
    const ev = r.eval || {};
    if (typeof ev.success_rate === "number") tile("Eval success", `${(ev.success_rate * 100).toFixed(ev.success_rate === 1 ? 0 : 1)} %`, typeof ev.episodes === "number" ? `over ${ev.episodes} episodes` : null, color);
    if (typeof ev.mean_return === "number") tile("Eval mean return", NR.fmt(ev.mean_return), typeof ev.mean_length === "number" ? `mean length ${NR.fmt(ev.mean_length)}` : null, color);
  });
  if (tiles.childNodes.length) main.appendChild(tiles);

  // --- learning curves
  if (data.curves) {
    const s = section("curves", "Learning curves", data.curves.runs.length > 1 ? `${data.curves.runs.length} runs` : null);
    NR.charts = new NR.Charts(s, data.curves, runs);
  }
  // --- periodic greedy evaluations during training (evals.csv), following the curves' controls
  if (data.evalCurves) {
    let host = document.getElementById("curves");
    if (host) host.appendChild(NR.el("h3", { class: "subhead", text: "Greedy evaluations during training" }));
    else host = section("curves", "Evaluations during training");
    NR.evalCharts = new NR.Charts(host, data.evalCurves, runs, NR.charts || null);
  }

  // --- evaluation
  const evalRuns = runs.map((r, i) => ({ r, i })).filter(({ r }) => r.eval);
  if (evalRuns.length) {
    const s = section("evaluation", "Evaluation");
    const flat = (obj, prefix, scalars, tables) => {
      for (const [k, v] of Object.entries(obj)) {
        const key = prefix ? `${prefix}.${k}` : k;
        if (v !== null && typeof v === "object" && !Array.isArray(v)) flat(v, key, scalars, tables);
        else if (Array.isArray(v) && v.length && v.every((x) => x !== null && typeof x === "object" && !Array.isArray(x))) tables[key] = v;
        else if (Array.isArray(v)) scalars[key] = v.length > 12 ? `[${v.slice(0, 12).map(NR.fmtFull).join(", ")}, … ${v.length} values]` : `[${v.map(NR.fmtFull).join(", ")}]`;
        else scalars[key] = v;
      }
    };
    const per = evalRuns.map(({ r }) => { const sc = {}, tb = {}; flat(r.eval, "", sc, tb); return { sc, tb }; });
    const keys = [];
    for (const p of per) for (const k of Object.keys(p.sc)) if (!keys.includes(k)) keys.push(k);
    const cell = (k, v) => {
      if (typeof v === "number") {
        const pct = /(^|[._])(success|rate|ratio|fraction)([._]|$)|_rate$/.test(k) && v >= 0 && v <= 1;
        return NR.el("td", { class: "num", title: String(v), text: pct ? `${(v * 100).toFixed(1)} %` : NR.fmtFull(v) });
      }
      if (typeof v === "boolean") return NR.el("td", {}, [NR.el("span", { class: `chip ${v ? "ok" : "bad"}`, text: String(v) })]);
      return NR.el("td", { text: v === undefined ? "" : v === null ? "–" : String(v) });
    };
    const head = NR.el("tr", {}, [NR.el("th", { text: "field" }), ...evalRuns.map(({ r, i }) => NR.el("th", {}, [runs.length > 1 ? NR.el("span", { class: "run-dot", style: `background:${NR.runColor(i)}` }) : null, runs.length > 1 ? r.name : "value"]))]);
    const rows = keys.map((k) => NR.el("tr", {}, [NR.el("td", { text: k }), ...per.map((p) => cell(k, p.sc[k]))]));
    s.appendChild(NR.el("div", { class: "scroll" }, [NR.el("table", { class: "grid", id: "eval-table" }, [NR.el("thead", {}, [head]), NR.el("tbody", {}, rows)])]));
    per.forEach((p, j) => {
      for (const [k, list] of Object.entries(p.tb)) {
        const cols = [];
        const flatList = list.map((o) => { const sc = {}; flat(o, "", sc, {}); for (const c of Object.keys(sc)) if (!cols.includes(c)) cols.push(c); return sc; });
        const t = NR.el("table", { class: "grid" }, [
          NR.el("thead", {}, [NR.el("tr", {}, cols.map((c) => NR.el("th", { text: c })))]),
          NR.el("tbody", {}, flatList.map((o) => NR.el("tr", {}, cols.map((c) => cell(c, o[c])))))]);
        const title = `${runs.length > 1 ? `${k} (${evalRuns[j].r.name})` : k} · ${list.length} row${list.length === 1 ? "" : "s"}`;
        // Long lists (every evaluation episode) start folded.
        s.appendChild(NR.el("details", { class: "subtable", open: list.length <= 12 }, [NR.el("summary", { text: title }), NR.el("div", { class: "scroll" }, [t])]));
      }
    });
  }

  // --- replay
  if (data.episodes.length) {
    const s = section("replay", "Episode replay", data.episodes.length > 1 ? `${data.episodes.length} episodes` : null);
    NR.replay = new NR.Replay(s, data.episodes, runs);
  }

  // --- configuration, verbatim, with light TOML colouring (comments, [tables], keys)
  const configs = runs.filter((r) => r.config !== null);
  if (configs.length) {
    const s = section("config", "Configuration", "resolved config.toml");
    for (const r of configs) {
      const pre = NR.el("pre", { class: "code" });
      for (const line of r.config.split("\n")) {
        const m = line.match(/^(\s*)([A-Za-z0-9_."-]+)(\s*=.*)$/);
        if (/^\s*#/.test(line)) pre.appendChild(NR.el("span", { class: "c", text: line }));
        else if (/^\s*\[/.test(line)) pre.appendChild(NR.el("span", { class: "h", text: line }));
        else if (m) pre.append(m[1], NR.el("span", { class: "k", text: m[2] }), m[3]);
        else pre.append(line);
        pre.append("\n");
      }
      s.appendChild(NR.el("details", { class: "config", open: configs.length === 1 ? undefined : undefined }, [NR.el("summary", { text: `${r.name}: config.toml (${r.config.split("\n").length} lines)` }), pre]));
    }
  }

  document.getElementById("footer").textContent = `${data.generator} · ${runs.map((r) => r.dir).join(" · ")}`;
  const ms = performance.now() - t0;
  window.navrlReport = { ready: true, buildMs: ms, readyAt: performance.now(), data, replay: NR.replay || null, charts: NR.charts || null };
  document.body.dataset.ready = "1";
})();
