// End-to-end test of the report page in headless Chromium (Debian's /usr/bin/chromium driven by
// playwright-core; no browser download). Run through run.sh, which builds the pages first.
//
// Checks: the page loads offline with no request leaving file://, no script errors; charts and
// the evaluation table are there; pressing play moves the robot (its drawn position and the
// canvas pixels change, and a robot-coloured disc is drawn where the page says it is); the drawn
// position is the same affine map of the stored pose at every step; the highlighted automaton
// state equals the state stored in episodes.json at every step; zooming a chart works; a
// mission's places are drawn with their names and colours, and its trail, legend and state
// chips follow the stored automaton state at every step. Saves screenshots.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { readFileSync, copyFileSync, mkdirSync } from "node:fs";
import { join } from "node:path";
import { pathToFileURL } from "node:url";
import { chromium } from "playwright-core";

const OUT = process.env.NAVRL_REPORT_OUT;
const FIXTURES = process.env.NAVRL_FIXTURES;
const SHOTS = process.env.NAVRL_SCREENSHOTS;
const FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync"];

let browser;
before(async () => {
  assert.ok(OUT && FIXTURES, "run through run.sh (NAVRL_REPORT_OUT, NAVRL_FIXTURES)");
  browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", args: FLAGS, headless: true });
});
after(async () => { if (browser) await browser.close(); });

/** Opens a report with the network cut off; returns the page and the problems seen. */
async function open(file) {
  const context = await browser.newContext({ viewport: { width: 1400, height: 1000 }, deviceScaleFactor: 1 });
  const page = await context.newPage();
  const problems = [];
  await page.route("**/*", (route) => {
    const url = route.request().url();
    if (url.startsWith("file:")) return route.continue();
    problems.push(`network request: ${url}`);
    return route.abort();
  });
  page.on("pageerror", (e) => problems.push(`page error: ${e.message}`));
  page.on("console", (m) => { if (m.type() === "error") problems.push(`console error: ${m.text()}`); });
  await page.goto(pathToFileURL(join(OUT, file)).href);
  await page.waitForSelector("body[data-ready='1']", { timeout: 10000 });
  return { page, context, problems };
}

const robot = (page) => page.$eval("#replay-canvas", (c) => ({ x: Number(c.dataset.robotX), y: Number(c.dataset.robotY), step: Number(c.dataset.step) }));
const canvasPixels = (page) => page.$eval("#replay-canvas", (c) => c.toDataURL());
const highlighted = (page) => page.$$eval(".automaton svg", (svgs) => svgs.map((s) => {
  const n = s.querySelectorAll(".node.current");
  return n.length === 1 ? Number(n[0].dataset.state) : -1;
}));
async function scrubTo(page, t) {
  await page.$eval("#replay-scrub", (el, t) => { el.value = String(t); el.dispatchEvent(new Event("input", { bubbles: true })); }, t);
}
/** Fraction of points on a ring inside the robot's disc that have the robot's colour. */
const robotColourAt = (page, x, y, r) => page.$eval("#replay-canvas", (c, [x, y, r]) => {
  const ctx = c.getContext("2d");
  const k = c.width / c.clientWidth;
  let hits = 0;
  for (let i = 0; i < 16; i++) {
    const a = (i / 16) * 2 * Math.PI;
    const d = ctx.getImageData(Math.round((x + Math.cos(a) * r) * k), Math.round((y + Math.sin(a) * r) * k), 1, 1).data;
    if (Math.abs(d[0] - 0x1e) < 40 && Math.abs(d[1] - 0x40) < 40 && Math.abs(d[2] - 0xaf) < 40) hits++;
  }
  return hits / 16;
}, [x, y, r]);

async function shoot(page, name, selector) {
  const path = join(OUT, name);
  if (selector) await page.locator(selector).screenshot({ path });
  else await page.screenshot({ path, fullPage: true });
  if (SHOTS) { mkdirSync(SHOTS, { recursive: true }); copyFileSync(path, join(SHOTS, name)); }
}

test("sapientino report: play moves the robot and the automaton highlight follows the stored episode", async () => {
  const stored = JSON.parse(readFileSync(join(FIXTURES, "sapientino-3colors-seed1", "episodes.json"), "utf8"));
  const { page, context, problems } = await open("sapientino.html");
  // curves for both runs, mean ± sd, and the evaluation table
  assert.ok(await page.locator(".chart canvas[data-column='return']").count() === 1, "a return chart");
  assert.ok(await page.locator(".chart canvas[data-column='success']").count() === 1, "a success chart");
  assert.ok((await page.locator("#eval-table tbody tr").count()) >= 4, "an evaluation table");
  assert.equal(await page.locator(".automaton svg .node").count(), 5, "the DFA has 5 states");

  const ep = stored[0];
  const before = await robot(page);
  const pixelsBefore = await canvasPixels(page);
  assert.equal(before.step, 0);
  assert.deepEqual(await highlighted(page), ep.steps[0].automata);

  await page.click("#replay-play");
  await page.waitForFunction(() => Number(document.getElementById("replay-canvas").dataset.step) >= 30, null, { timeout: 10000 });
  await page.click("#replay-play"); // pause
  const moved = await robot(page);
  assert.ok(Math.hypot(moved.x - before.x, moved.y - before.y) > 20, `robot moved on screen: ${JSON.stringify([before, moved])}`);
  assert.notEqual(await canvasPixels(page), pixelsBefore, "the canvas changed");
  assert.deepEqual(await highlighted(page), ep.steps[moved.step].automata, `state highlight at step ${moved.step}`);
  await shoot(page, "sapientino-replay.png", "#replay");

  // Every step: the highlight is the stored state; the drawn position is one affine map of the pose.
  const T = ep.steps.length;
  const pts = [];
  for (let t = 0; t < T; t++) {
    await scrubTo(page, t);
    const r = await robot(page);
    assert.equal(r.step, t);
    assert.deepEqual(await highlighted(page), ep.steps[t].automata, `automaton highlight at step ${t}`);
    pts.push([ep.steps[t].pose.x, ep.steps[t].pose.y, r.x, r.y]);
  }
  const farX = pts.reduce((b, p) => (Math.abs(p[0] - pts[0][0]) > Math.abs(b[0] - pts[0][0]) ? p : b));
  const farY = pts.reduce((b, p) => (Math.abs(p[1] - pts[0][1]) > Math.abs(b[1] - pts[0][1]) ? p : b));
  const sx = (farX[2] - pts[0][2]) / (farX[0] - pts[0][0]);
  const sy = (farY[3] - pts[0][3]) / (farY[1] - pts[0][1]);
  assert.ok(sx > 10 && sy > 10, `scale ${sx}, ${sy} (y grows downward on screen, like Sapientino rows)`);
  for (const [x, y, px, py] of pts) {
    assert.ok(Math.abs(pts[0][2] + (x - pts[0][0]) * sx - px) < 0.05 && Math.abs(pts[0][3] + (y - pts[0][1]) * sy - py) < 0.05, `drawn (${px}, ${py}) for pose (${x}, ${y})`);
  }
  const last = await robot(page);
  assert.ok(await robotColourAt(page, last.x, last.y, 0.25 * sx * 0.8) >= 0.5, "a robot-coloured disc where the robot is said to be");
  // the accepting state is reached and shown as such
  assert.equal(await page.locator(".automaton .node.current.accepting").count(), 1);

  // the episode picker switches to the second episode (its first beep is out of order)
  await page.selectOption("#episode-picker", "1");
  const ep2 = stored[1];
  const firstBeep = ep2.steps.findIndex((s) => s.labels !== 0);
  await scrubTo(page, firstBeep);
  assert.deepEqual(await highlighted(page), ep2.steps[firstBeep].automata, "an out-of-order beep leaves the DFA where it is");
  assert.equal(ep2.steps[firstBeep].automata[0], 0);

  // zoom: dragging on a chart narrows every chart's x range; double-click resets
  const chart = page.locator(".chart canvas[data-column='return']");
  await chart.scrollIntoViewIfNeeded();
  const box = await chart.boundingBox();
  await page.mouse.move(box.x + box.width * 0.4, box.y + 80);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width * 0.7, box.y + 90, { steps: 5 });
  await page.mouse.up();
  const range = await page.evaluate(() => window.navrlReport.charts.state.xrange);
  assert.ok(Array.isArray(range) && range[1] > range[0], `zoomed to ${range}`);
  await page.mouse.dblclick(box.x + box.width * 0.5, box.y + 80);
  assert.equal(await page.evaluate(() => window.navrlReport.charts.state.xrange), null);

  await scrubTo(page, 0);
  await page.selectOption("#episode-picker", "0");
  await scrubTo(page, 47);
  await page.evaluate(() => window.scrollTo(0, 0));
  await shoot(page, "sapientino-report.png");
  assert.deepEqual(problems, []);
  await context.close();
});

test("navigation report: laser beams and target drawn, robot moves", async () => {
  const stored = JSON.parse(readFileSync(join(FIXTURES, "diffdrive-nav", "episodes.json"), "utf8"));
  const { page, context, problems } = await open("diffdrive.html");
  assert.equal(await page.locator(".automaton").count(), 0, "no automaton graph without temporal goals");
  assert.ok((await page.locator(".subtable table tbody tr").count()) === 3, "per-map results table");
  const before = await robot(page);
  await page.selectOption("#replay-speed", "16");
  await page.click("#replay-play");
  await page.waitForFunction(() => Number(document.getElementById("replay-canvas").dataset.step) >= 150, null, { timeout: 10000 });
  await page.click("#replay-play");
  const after = await robot(page);
  assert.ok(Math.hypot(after.x - before.x, after.y - before.y) > 20, "robot moved on screen");
  // y grows upward in this world: a pose with larger y is drawn higher up
  const ep = stored[0];
  const t = after.step;
  const dy = ep.steps[t].pose.y - ep.steps[0].pose.y;
  assert.ok(Math.sign(after.y - before.y) === -Math.sign(dy) || Math.abs(dy) < 0.05, "y up is drawn up");
  await scrubTo(page, 140);
  await shoot(page, "diffdrive-replay.png", "#replay");
  await page.evaluate(() => window.scrollTo(0, 0));
  await shoot(page, "diffdrive-report.png");
  assert.deepEqual(problems, []);
  await context.close();
});

/** Fraction of `points` ([x, y] in CSS pixels) whose canvas colour is within `tol` of `rgb`. */
const colourShare = (page, points, rgb, tol) => page.$eval("#replay-canvas", (c, [points, rgb, tol]) => {
  const ctx = c.getContext("2d");
  const k = c.width / c.clientWidth;
  let hits = 0;
  for (const [x, y] of points) {
    const d = ctx.getImageData(Math.round(x * k), Math.round(y * k), 1, 1).data;
    if ([0, 1, 2].every((i) => Math.abs(d[i] - rgb[i]) <= tol)) hits++;
  }
  return hits / points.length;
}, [points, rgb, tol]);
const rgbOf = (hex) => [0, 2, 4].map((i) => parseInt(hex.slice(1 + i, 3 + i), 16));
/** A colour at `alpha` over white, as the canvas blends it. */
const overWhite = (rgb, alpha) => rgb.map((c) => c * alpha + 255 * (1 - alpha));

test("mission report: places drawn with their names, trail and legend follow the automaton state", async () => {
  const stored = JSON.parse(readFileSync(join(FIXTURES, "diffdrive-mission", "episodes.json"), "utf8"));
  const { page, context, problems } = await open("mission.html");
  const ep = stored[0];
  const packed = await page.evaluate(() => JSON.parse(document.getElementById("navrl-data").textContent).episodes[0]);
  assert.equal(await page.locator(".automaton svg").count(), 1, "the mission's DFA is drawn");

  // Every place of the scene is drawn, named, where an affine map of its centre says, in its colour.
  const drawn = JSON.parse(await page.$eval("#replay-canvas", (c) => c.dataset.regions));
  assert.deepEqual(drawn.map((r) => r.name), ep.scene.regions.map((r) => r.name));
  assert.deepEqual(drawn.map((r) => r.inside), ep.scene.regions.map(() => false), "the episode starts outside every place");
  const start = await robot(page);
  const p0 = ep.steps[0].pose;
  const [kitchen, charger] = drawn;
  const kc = ep.scene.regions[0].points.reduce((a, q) => [a[0] + q[0] / 4, a[1] + q[1] / 4], [0, 0]);
  const sx = (charger.x - start.x) / (ep.scene.regions[1].circle[0] - p0.x);
  const sy = (charger.y - start.y) / (ep.scene.regions[1].circle[1] - p0.y);
  assert.ok(sx > 10 && sy < -10, `scale ${sx}, ${sy} (y grows upward in this world)`);
  assert.ok(Math.abs(start.x + (kc[0] - p0.x) * sx - kitchen.x) < 1 && Math.abs(start.y + (kc[1] - p0.y) * sy - kitchen.y) < 1, "kitchen at its centre");
  for (const [i, r] of ep.scene.regions.entries()) {
    const colour = rgbOf(packed.scene.regions[i].color);
    const c = drawn[i];
    // points between the name and the edge: above and below the centre
    const reach = r.circle ? r.circle[2] * Math.abs(sx) * 0.6 : 0.3 * Math.abs(sx);
    const pts = [-1, 1].flatMap((s) => [[c.x, c.y + s * reach], [c.x - 4, c.y + s * reach], [c.x + 4, c.y + s * reach]]);
    assert.ok(await colourShare(page, pts, overWhite(colour, 0.22), 14) >= 0.5, `${r.name} filled in ${packed.scene.regions[i].color}`);
  }
  assert.deepEqual(rgbOf(packed.scene.regions[2].color), [225, 60, 50], "the hazard in red, as navrl render draws it");

  // Every step: the stored states are shown (chips, graph, canvas), the trail is cut into runs of
  // one state, the legend lists the states so far, and a place the robot is in is marked.
  const T = ep.steps.length;
  let sawInside = false;
  for (let t = 0; t < T; t++) {
    await scrubTo(page, t);
    const st = ep.steps[t].automata;
    const ds = await page.$eval("#replay-canvas", (c) => ({ states: c.dataset.states, trail: JSON.parse(c.dataset.trail), legend: c.dataset.legend, regions: JSON.parse(c.dataset.regions) }));
    assert.equal(ds.states, st.join(","), `canvas state at step ${t}`);
    assert.equal(await page.$eval("#replay-states", (e) => e.dataset.states), st.join(","), `chips at step ${t}`);
    assert.deepEqual(await highlighted(page), st, `graph highlight at step ${t}`);
    const runs = [];
    for (let k = 0; k <= t; k++) {
      const q = ep.steps[k].automata[0];
      if (runs.length && runs[runs.length - 1][0] === q) runs[runs.length - 1][2] = k; else runs.push([q, k, k]);
    }
    assert.deepEqual(ds.trail, runs, `trail runs at step ${t}`);
    assert.equal(ds.legend, [...new Set(runs.map((r) => r[0]))].join(","), `legend at step ${t}`);
    const names = ep.steps[t].labels === 0 ? [] : ep.propositions.filter((_, k) => (ep.steps[t].labels >> k) & 1);
    for (const r of ds.regions) assert.equal(r.inside, names.includes(r.name), `${r.name} inside at step ${t}`);
    sawInside ||= ds.regions.some((r) => r.inside);
  }
  assert.ok(sawInside, "the robot visits a place");
  // Events are the places entered (a label becoming true), not every step inside one.
  const entered = ep.steps.filter((s, t) => t > 0 && (s.labels & ~ep.steps[t - 1].labels) !== 0).length;
  assert.equal(await page.locator(".events li").count(), entered, "one event per place entered");
  const runs = JSON.parse(await page.$eval("#replay-canvas", (c) => c.dataset.trail));
  assert.ok(runs.length >= 3, `the mission passes through at least three states: ${JSON.stringify(runs)}`);
  assert.equal(await page.locator(".automaton .node.current.accepting").count(), 1, "the mission is accomplished");
  // The trail is drawn in each run's state colour: sample the middle of a long run's segments.
  for (const [q, a, b] of runs.filter(([, a, b]) => b - a >= 12)) {
    const pts = [];
    for (let k = a + 3; k < b - 3; k += 2) {
      const [p, n] = [ep.steps[k].pose, ep.steps[k + 1].pose];
      pts.push([start.x + ((p.x + n.x) / 2 - p0.x) * sx, start.y + ((p.y + n.y) / 2 - p0.y) * sy]);
    }
    const colour = rgbOf(packed.state_colors[q % packed.state_colors.length]);
    assert.ok(await colourShare(page, pts, overWhite(colour, 0.9), 40) >= 0.6, `trail of state ${q} in its colour`);
  }
  await shoot(page, "mission-replay.png", "#replay");

  // The second episode enters the hazard: the DFA ends in its rejecting sink, the hazard is marked.
  await page.selectOption("#episode-picker", "1");
  const bad = stored[1];
  await scrubTo(page, bad.steps.length - 1);
  const last = JSON.parse(await page.$eval("#replay-canvas", (c) => c.dataset.regions));
  assert.ok(last.find((r) => r.name === "hazard").inside, "the robot ends in the hazard");
  assert.equal(await page.$eval("#replay-canvas", (c) => c.dataset.states), bad.steps[bad.steps.length - 1].automata.join(","));
  assert.equal(bad.success, false);
  assert.deepEqual(problems, []);
  await context.close();
});

test("axis ticks end on nearly flat series (an EMA of a constant differs from it by an ulp)", async () => {
  const { page, context, problems } = await open("sapientino.html");
  const ticks = await page.evaluate(() => [NR.ticks(1000, 1000.0000000000001, 5), NR.ticks(0, 1, 5), NR.ticks(2, 2, 5)]);
  assert.ok(ticks[0].length >= 1 && ticks[0].length <= 10, `flat: ${ticks[0]}`);
  assert.deepEqual(ticks[1], [0, 0.2, 0.4, 0.6000000000000001, 0.8, 1]);
  assert.deepEqual(ticks[2], [2]);
  assert.deepEqual(problems, []);
  await context.close();
});
