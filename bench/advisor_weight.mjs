// What the size advisor costs a product page (issue 16's goals), in headless Chromium on the
// built example shop (dist/examples/shop.html), served here with gzip as a CDN would:
//   before any interaction: bytes over the wire the embed adds (goal ≤ 10 KB gzip), the longest
//     task (goal: none > 50 ms), layout shift (goal 0);
//   a first recommendation: every byte fetched from the first click to the size on screen (JS +
//     wasm + sizing file + chart; goal ≤ 150 KB gzip);
//   on Lighthouse's Slow 4G profile (150 ms RTT, 1.6 Mbps down, 4× CPU slowdown, via CDP): the
//     advisor ready after the click, the recommendation after submitting height and weight, and
//     the body on screen after "See my body"; cold (empty cache) and warm. Height and weight are
//     submitted 3 s after the questions show (a shopper's typing time).
// Medians of --runs (default 5) fresh pages. `npm run build` first.
//   node bench/advisor_weight.mjs [--runs N]
import fs from "node:fs";
import http from "node:http";
import os from "node:os";
import path from "node:path";
import zlib from "node:zlib";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const kRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");
const kDist = path.join(kRoot, "dist");
const kRuns = Number(process.argv[process.argv.indexOf("--runs") + 1]) || 5;
const kTypingMs = 3000; // from the questions on screen to submitting height and weight
const kTypes = {
  ".html": "text/html",
  ".js": "text/javascript",
  ".json": "application/json",
  ".wasm": "application/wasm",
  ".css": "text/css",
};
const kSlow4G = {
  latency: 150,
  downloadThroughput: (1.6e6 / 8) * 1.024,
  uploadThroughput: (750e3 / 8) * 1.024,
};

/** A static server on dist/ that gzips (level 9) whatever the browser accepts gzipped. */
function serve() {
  const cache = new Map();
  const server = http.createServer((req, res) => {
    const file = path.join(kDist, decodeURIComponent(new URL(req.url, "http://x").pathname));
    if (!file.startsWith(kDist) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) {
      res.writeHead(404).end();
      return;
    }
    const type = kTypes[path.extname(file)] ?? "application/octet-stream";
    const raw = fs.readFileSync(file);
    if (!/gzip/.test(req.headers["accept-encoding"] ?? "")) {
      res.writeHead(200, { "Content-Type": type, "Cache-Control": "max-age=3600" }).end(raw);
      return;
    }
    if (!cache.has(file)) cache.set(file, zlib.gzipSync(raw, { level: 9 }));
    res.writeHead(200, {
      "Content-Type": type,
      "Content-Encoding": "gzip",
      "Cache-Control": "max-age=3600",
    });
    res.end(cache.get(file));
  });
  return new Promise((resolve) => server.listen(0, "127.0.0.1", () => resolve(server)));
}

function median(xs) {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
}

/** Bytes on the wire per request, from CDP (encodedDataLength: headers excluded, body gzip). */
async function wireCounter(cdp) {
  const urls = new Map();
  const log = [];
  cdp.on("Network.requestWillBeSent", (e) => urls.set(e.requestId, e.request.url));
  cdp.on("Network.responseReceived", (e) => urls.set(e.requestId, e.response.url));
  cdp.on("Network.loadingFinished", (e) =>
    log.push({ url: urls.get(e.requestId), bytes: e.encodedDataLength, headers: 0 }),
  );
  return log;
}

async function run(context, base, { throttle, cdpOf }) {
  const page = await context.newPage();
  const cdp = await context.newCDPSession(page);
  await cdp.send("Network.enable");
  if (throttle) {
    await cdp.send("Network.emulateNetworkConditions", { offline: false, ...kSlow4G });
    await cdp.send("Emulation.setCPUThrottlingRate", { rate: 4 });
  }
  const wire = await wireCounter(cdp);
  await page.addInitScript(() => {
    window.__perf = { shift: 0, longest: 0 };
    new PerformanceObserver((l) =>
      l.getEntries().forEach((e) => (window.__perf.shift += e.hadRecentInput ? 0 : e.value)),
    ).observe({ type: "layout-shift", buffered: true });
    new PerformanceObserver((l) =>
      l
        .getEntries()
        .forEach((e) => (window.__perf.longest = Math.max(window.__perf.longest, e.duration))),
    ).observe({ type: "longtask", buffered: true });
  });
  await page.goto(new URL("examples/shop.html", base).href, { waitUntil: "load" });
  await page.waitForFunction(() => customElements.get("bodyfit-size-advisor"));
  await page.waitForTimeout(throttle ? 1500 : 500); // let anything idle-scheduled run
  const before = await page.evaluate(() => ({ ...window.__perf }));
  const beforeWire = wire.filter((w) => !/shop\.html$/.test(w.url));
  const nBefore = wire.length;
  const root = page.locator("#advisor-top");
  const t0 = Date.now();
  await root.locator('button[part="button"]').click();
  await root.locator('input[name="h-cm"]').waitFor({ timeout: 120_000 });
  const readyMs = Date.now() - t0;
  await page.evaluate(() => (window.__perf.longest = 0));
  await root.locator('input[name="h-cm"]').fill("165");
  await root.locator('input[name="w-kg"]').fill("60");
  // A shopper takes seconds to type two numbers; the advisor warms its engine up meanwhile (its
  // longest task in that time is reported).
  await page.waitForTimeout(kTypingMs);
  const longestTyping = await page.evaluate(() => window.__perf.longest);
  // Submit → the next frame with the question or the size on it, timed in the page (the click
  // and the wait through the test driver would add its own round trips).
  const recommendMs = await page.evaluate(async () => {
    const root = document.getElementById("advisor-top").shadowRoot;
    const t = performance.now();
    root.querySelector('button[type="submit"]').click();
    await new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));
    if (!root.querySelector('form[data-form="question"], [part="result"]'))
      throw new Error("no recommendation after submit");
    return performance.now() - t;
  });
  const engineMs = await page.evaluate(
    () => performance.getEntriesByName("bodyfit-advisor:recommend")[0]?.duration ?? NaN,
  );
  const firstWire = wire.slice(nBefore);
  const shiftAfterOpen = await page.evaluate(() => window.__perf.shift);
  await root
    .locator('button[data-action="skip"]')
    .click()
    .catch(() => {});
  await root.locator('[part="result"]').waitFor();
  const t2 = Date.now();
  await root.locator('button[data-action="body"]').click();
  await root.locator(".legend:not([hidden])").waitFor({ timeout: 300_000 });
  const bodyMs = Date.now() - t2;
  await page.close();
  const sum = (list) => list.reduce((s, w) => s + w.bytes, 0);
  void cdpOf;
  return {
    beforeBytes: sum(beforeWire),
    beforeFiles: beforeWire.map((w) => path.basename(w.url)),
    longest: before.longest,
    shift: before.shift,
    shiftAfterOpen,
    firstBytes: sum(beforeWire) + sum(firstWire),
    firstFiles: firstWire.map((w) => `${path.basename(w.url)} ${w.bytes}`),
    readyMs,
    longestTyping,
    recommendMs,
    engineMs,
    bodyMs,
  };
}

const server = await serve();
const base = `http://127.0.0.1:${server.address().port}/`;
const launch = async () => {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-bench-"));
  const context = await chromium.launchPersistentContext(dir, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: [
      "--no-sandbox",
      "--disable-gpu",
      "--use-angle=swiftshader",
      "--enable-unsafe-swiftshader",
      "--disable-dev-shm-usage",
    ],
    viewport: { width: 390, height: 844 },
  });
  return {
    context,
    close: async () => (await context.close(), fs.rmSync(dir, { recursive: true, force: true })),
  };
};

/** Lighthouse's Slow 4G CPU slowdown on a page (the network does not matter for a long task). */
async function slowCpu(context, page) {
  const cdp = await context.newCDPSession(page);
  await cdp.send("Emulation.setCPUThrottlingRate", { rate: 4 });
}

/** Keeps the longest task the page has run in window.__longest (reset it to measure a stretch). */
function observeLongestTask(page) {
  return page.addInitScript(() => {
    window.__longest = 0;
    new PerformanceObserver((l) =>
      l.getEntries().forEach((e) => (window.__longest = Math.max(window.__longest, e.duration))),
    ).observe({ type: "longtask", buffered: true });
  });
}

/**
 * The embed's own longest task: the page loads with its script held back, settles, and then the
 * same script is added (as a tag manager would), so the page's own first layout is not counted.
 */
async function embedOnly(context, throttle) {
  const page = await context.newPage();
  if (throttle) await slowCpu(context, page);
  let held = true;
  await page.route(/assets\/shop-[^/]*\.js$/, (route) => (held ? route.abort() : route.continue()));
  let src = null;
  page.on("request", (r) => /assets\/shop-[^/]*\.js$/.test(r.url()) && (src ??= r.url()));
  await observeLongestTask(page);
  await page.goto(new URL("examples/shop.html", base).href, { waitUntil: "load" });
  await page.waitForTimeout(1000);
  held = false;
  const longest = await page.evaluate(async (url) => {
    window.__longest = 0;
    const script = document.createElement("script");
    script.type = "module";
    script.src = url;
    document.head.append(script);
    await customElements.whenDefined("bodyfit-size-advisor");
    await new Promise((r) => setTimeout(r, 500));
    return window.__longest;
  }, src);
  await page.close();
  return longest;
}

/** The same page with the embed's script blocked: what the shop page costs by itself. */
async function baseline(context, throttle) {
  const page = await context.newPage();
  if (throttle) await slowCpu(context, page);
  await page.route(/assets\/shop-[^/]*\.js$/, (route) => route.abort());
  await observeLongestTask(page);
  await page.goto(new URL("examples/shop.html", base).href, { waitUntil: "load" });
  await page.waitForTimeout(500);
  const longest = await page.evaluate(() => window.__longest);
  await page.close();
  return longest;
}

const results = { fast: [], cold: [], warm: [] };
const baselines = { fast: [], slow: [] };
const embedTasks = { fast: [], slow: [] };
for (let i = 0; i < kRuns; i++) {
  let b = await launch();
  baselines.fast.push(await baseline(b.context, false));
  embedTasks.fast.push(await embedOnly(b.context, false));
  baselines.slow.push(await baseline(b.context, true));
  embedTasks.slow.push(await embedOnly(b.context, true));
  await b.close();
  b = await launch();
  results.fast.push(await run(b.context, base, {}));
  await b.close();
  b = await launch(); // a fresh profile: an empty cache
  results.cold.push(await run(b.context, base, { throttle: true }));
  results.warm.push(await run(b.context, base, { throttle: true })); // same profile: cached
  await b.close();
}
server.close();

const m = (set, key) => median(results[set].map((r) => r[key]));
const kb = (bytes) => `${(bytes / 1024).toFixed(1)} KB`;
const first = results.fast[0];
console.log(`size advisor on the example shop, medians of ${kRuns} runs (gzip -9 over the wire)`);
console.log(
  `  before interaction: ${kb(m("fast", "beforeBytes"))} gzip (goal ≤ 10 KB) — ${first.beforeFiles.join(", ")}`,
);
console.log(
  `  longest task before interaction: ${m("fast", "longest").toFixed(0)} ms unthrottled, ${m("cold", "longest").toFixed(0)} ms at 4× CPU (goal ≤ 50 ms; 0 = no task over 50 ms); the page without the embed: ${median(baselines.fast).toFixed(0)} ms unthrottled, ${median(baselines.slow).toFixed(0)} ms at 4× CPU; the embed's own (its script added after the page settled): ${median(embedTasks.fast).toFixed(0)} ms unthrottled, ${median(embedTasks.slow).toFixed(0)} ms at 4× CPU`,
);
console.log(
  `  layout shift before interaction: ${m("fast", "shift").toFixed(4)} (goal 0); after opening the advisor: ${m("fast", "shiftAfterOpen").toFixed(4)}`,
);
console.log(`  first recommendation: ${kb(m("fast", "firstBytes"))} gzip in all (goal ≤ 150 KB):`);
for (const f of first.firstFiles) console.log(`    ${f}`);
for (const set of ["fast", "cold", "warm"]) {
  const label = {
    fast: "unthrottled",
    cold: "Slow 4G + 4× CPU, cold cache",
    warm: "Slow 4G + 4× CPU, warm cache",
  }[set];
  console.log(
    `  ${label}: advisor ready after the click ${m(set, "readyMs")} ms, longest task while typing (${kTypingMs / 1000} s) ${m(set, "longestTyping").toFixed(0)} ms, recommendation on screen after submit ${m(set, "recommendMs").toFixed(0)} ms (the engine's call ${m(set, "engineMs").toFixed(0)} ms), body on screen after "See my body" ${m(set, "bodyMs")} ms`,
  );
}
