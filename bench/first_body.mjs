// First body on screen in the built app (dist/), the web app's load-time goal (issue 7: ≤ 1.5 s
// from a localhost load), in Debian's headless Chromium with SwiftShader WebGL. Two cases, each
// run in a new browser with a new profile:
//   first visit   its first page (no HTTP cache, no compiled JavaScript or wasm cached)
//   return visit  the next pages of that profile (its disk cache holds the files and V8's code
//                 cache; the browser and its GPU process are warm)
// "First body" is the page's own `painted` milestone: the first estimated body has been drawn
// and composited. Prints the median and range of each case, and the median milestones.
// Usage: node bench/first_body.mjs [runs per case, default 5]
import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { kChromiumArgs, kDistDir, kViewport } from "../tests/web/helpers.mjs";
import { startServer } from "../tools/serve.mjs";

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

async function launch() {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-bench-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: kChromiumArgs,
    viewport: kViewport,
  });
  return {
    context,
    async close() {
      await context.close();
      fs.rmSync(profile, { recursive: true, force: true });
    },
  };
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

if (!fs.existsSync(path.join(kDistDir, "index.html"))) {
  console.error(`${kDistDir}/index.html not found: run \`npm run build\` first`);
  process.exit(1);
}
const server = await startServer({ dir: kDistDir, port: 0 });
const cases = { "first visit": [], "return visit": [] };
try {
  for (let i = 0; i < runs; i++) {
    const browser = await launch();
    try {
      cases["first visit"].push(await firstBody(browser.context, server.url));
      for (let j = 0; j < 2; j++)
        cases["return visit"].push(await firstBody(browser.context, server.url));
    } finally {
      await browser.close();
    }
  }
} finally {
  await server.close();
}
console.log(
  `first body on screen, ms from navigation start (${os.cpus().length} cores, SwiftShader)`,
);
for (const [name, samples] of Object.entries(cases)) report(name, samples);
