// First body on screen in the built app (dist/), the web app's load-time goal (issue 7: ≤ 1.5 s
// from a localhost load), in Debian's headless Chromium with SwiftShader WebGL. Two cases, each
// run in a new browser with a new profile:
//   first visit   its first page (no HTTP cache, no compiled JavaScript or wasm cached)
//   return visit  the next pages of that profile (its disk cache holds the files and V8's code
//                 cache; the browser and its GPU process are warm)
// "First body" is the page's own `painted` milestone: the first estimated body has been drawn
// and composited. Prints the median and range of each case, and the median milestones.
// Usage: node bench/first_body.mjs [runs per case, default 5]
import os from "node:os";
import { startBrowser } from "../tests/web/helpers.mjs";

const runs = Number(process.argv[2] ?? 5);
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

async function firstBody(context, url) {
  const page = await context.newPage();
  try {
    await page.goto(url);
    await page.waitForFunction(() => window.__bodyfit?.firstBodyMs, null, { timeout: 90_000 });
    return await page.evaluate(() => window.__bodyfit.marks);
  } finally {
    await page.close();
  }
}

function report(name, samples) {
  const painted = samples.map((m) => m.painted);
  const keys = Object.keys(samples[0]);
  const milestones = keys.map((k) => `${k} ${median(samples.map((m) => m[k] ?? NaN))}`);
  console.log(
    `${name.padEnd(13)} median ${median(painted)} ms (${Math.min(...painted)}–${Math.max(...painted)}, ` +
      `n = ${painted.length}); milestones: ${milestones.join(", ")}`,
  );
}

// Each run: a new browser with a new profile, serving dist/ (the browser tests' own set-up).
const cases = { "first visit": [], "return visit": [] };
for (let i = 0; i < runs; i++) {
  const browser = await startBrowser();
  try {
    const url = browser.server.url;
    cases["first visit"].push(await firstBody(browser.context, url));
    for (let j = 0; j < 2; j++) cases["return visit"].push(await firstBody(browser.context, url));
  } finally {
    await browser.close();
  }
}
console.log(
  `first body on screen, ms from navigation start (${os.cpus().length} cores, SwiftShader)`,
);
for (const [name, samples] of Object.entries(cases)) report(name, samples);
