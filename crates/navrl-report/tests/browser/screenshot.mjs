// Screenshots of a real run's report for the docs (not a test):
//
//   node crates/navrl-report/tests/browser/screenshot.mjs RUN_DIR/report.html OUT_PREFIX [FRACTION]
//
// writes OUT_PREFIX-report.png (the whole page) and OUT_PREFIX-replay.png (the replay panel,
// scrubbed to FRACTION of the first recorded episode, default 0.6). Uses Debian's chromium
// through playwright-core, like the browser test (run run.sh once to install them).
import { chromium } from "playwright-core";
import { resolve } from "node:path";
import { pathToFileURL } from "node:url";

const [file, prefix, fraction = "0.6"] = process.argv.slice(2);
if (!file || !prefix) {
  console.error("usage: node screenshot.mjs REPORT.html OUT_PREFIX [FRACTION]");
  process.exit(2);
}
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu"],
  headless: true,
});
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 1000 }, deviceScaleFactor: 1 });
  page.on("pageerror", (e) => console.error(`page error: ${e.stack || e.message}`));
  page.on("console", (m) => { if (m.type() === "error") console.error(`console error: ${m.text()}`); });
  await page.goto(pathToFileURL(resolve(file)).href, { timeout: 120000 });
  await page.waitForSelector("body[data-ready='1']", { timeout: 30000 });
  await page.$eval("#replay-scrub", (el, f) => {
    el.value = String(Math.round(Number(el.max) * f));
    el.dispatchEvent(new Event("input", { bubbles: true }));
  }, Number(fraction));
  await page.locator("#replay").screenshot({ path: `${prefix}-replay.png` });
  await page.screenshot({ path: `${prefix}-report.png`, fullPage: true });
  console.log(`${prefix}-replay.png ${prefix}-report.png`);
} finally {
  await browser.close();
}
