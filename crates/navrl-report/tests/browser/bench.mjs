// Load time of report pages in headless Chromium: `node bench.mjs PAGE.html [PAGE.html ...]`.
// For each page, five fresh loads; prints the median time from navigation start to the page
// being built (body[data-ready]) and to the first frame after it, plus the file size.
import { statSync } from "node:fs";
import { resolve } from "node:path";
import { pathToFileURL } from "node:url";
import { chromium } from "playwright-core";

const FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync"];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", args: FLAGS, headless: true });
const median = (v) => [...v].sort((a, b) => a - b)[v.length >> 1];
for (const file of process.argv.slice(2)) {
  const ready = [], painted = [], build = [];
  for (let i = 0; i < 5; i++) {
    const context = await browser.newContext({ viewport: { width: 1400, height: 1000 } });
    const page = await context.newPage();
    await page.goto(pathToFileURL(resolve(file)).href, { waitUntil: "commit" });
    await page.waitForSelector("body[data-ready='1']", { timeout: 60000 });
    const t = await page.evaluate(() => new Promise((res) => requestAnimationFrame(() => res({ ready: window.navrlReport.readyAt, build: window.navrlReport.buildMs, painted: performance.now() }))));
    ready.push(t.ready); painted.push(t.painted); build.push(t.build);
    await context.close();
  }
  const mb = statSync(file).size / 1e6;
  console.log(`${file}: ${mb.toFixed(2)} MB; navigation start to page built ${median(ready).toFixed(0)} ms (scripts ${median(build).toFixed(0)} ms), to first frame ${median(painted).toFixed(0)} ms (median of 5)`);
}
await browser.close();
