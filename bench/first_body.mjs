// First body on screen in the built app (dist/), in Debian's headless Chromium with SwiftShader
// WebGL, over three network profiles, against the floor: the page's own viewer drawing the same
// mean body from a plain mesh file with no wasm, no model and no estimate (bench/floor/).
//
//   localhost  no throttling
//   desktop    10 Mbps down, 5 Mbps up, 40 ms round trip
//   slow 4G    Lighthouse's mobile profile: 1.6 Mbps down, 750 kbps up, 150 ms, 4× CPU slowdown
//
// Network conditions and the CPU slowdown go through CDP (Network.emulateNetworkConditions,
// Emulation.setCPUThrottlingRate), from the gzip/brotli-precompressed static server the app ships
// (tools/serve.mjs). Per profile and run, a new browser with a new profile:
//   first visit   nothing cached
//   return visit  the same profile again (HTTP cache, service worker, V8's code cache)
//   offline       the same profile with the network off (context.setOffline)
// "First body" is the page's own `painted` milestone (ms from navigation start). Prints each
// case's median and range, and the bytes each asset took over the wire (body bytes as sent).
// Usage: node bench/first_body.mjs [runs per profile, default 3] [profile names...]
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import zlib from "node:zlib";
import { build } from "vite";
import { chromium } from "playwright-core";
import { createBodyfit } from "bodyfit";
import { startServer } from "../tools/serve.mjs";
import { kChromiumArgs, kDistDir, kRepoRoot } from "../tests/web/helpers.mjs";

const runs = Number(process.argv[2] ?? 3);
const kProfiles = {
  localhost: null,
  desktop: { latency: 40, down: 10e6, up: 5e6, cpu: 1 },
  "slow 4G": { latency: 150, down: 1.6e6, up: 0.75e6, cpu: 4 },
};
const only = process.argv.slice(3);
const profiles = Object.entries(kProfiles).filter(([n]) => only.length === 0 || only.includes(n));
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

/** The floor page, built once: bench/floor with the female mean body as mesh.bin (+ .gz). */
async function buildFloor() {
  const outDir = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-floor-"));
  await build({
    configFile: false,
    logLevel: "warn",
    root: path.join(kRepoRoot, "bench/floor"),
    base: "./",
    build: { outDir, emptyOutDir: true },
  });
  const bodyfit = await createBodyfit();
  const model = bodyfit.loadModelBytes(
    fs.readFileSync(path.join(kRepoRoot, "data/models/female.bfmodel")),
  );
  const { positions, normals, indices, vertexCount, triangleCount } = model.meanBody;
  const mesh = Buffer.concat([
    Buffer.from(new Uint32Array([vertexCount, triangleCount]).buffer),
    Buffer.from(positions.buffer, positions.byteOffset, positions.byteLength),
    Buffer.from(normals.buffer, normals.byteOffset, normals.byteLength),
    Buffer.from(new Uint32Array(indices).buffer),
  ]);
  model.dispose();
  fs.writeFileSync(path.join(outDir, "mesh.bin"), mesh);
  for (const file of fs.readdirSync(outDir, { recursive: true })) {
    const full = path.join(outDir, file);
    if (/\.(html|js|bin)$/.test(file))
      fs.writeFileSync(`${full}.gz`, zlib.gzipSync(fs.readFileSync(full), { level: 9 }));
  }
  return outDir;
}

/** Requests as served: path → body bytes, reset per visit. */
function byteLog() {
  let entries = [];
  return {
    onResponse: (e) => entries.push(e),
    take() {
      const out = entries;
      entries = [];
      return out;
    },
  };
}

async function throttle(page, profile, offline = false) {
  const cdp = await page.context().newCDPSession(page);
  await cdp.send("Network.enable");
  if (profile || offline)
    await cdp.send("Network.emulateNetworkConditions", {
      offline,
      latency: profile?.latency ?? 0,
      downloadThroughput: profile ? profile.down / 8 : -1,
      uploadThroughput: profile ? profile.up / 8 : -1,
    });
  if (profile?.cpu > 1) await cdp.send("Emulation.setCPUThrottlingRate", { rate: profile.cpu });
}

/** One visit: {painted, marks}. Leaves the service worker installed when `waitForOffline`. */
async function visit(
  context,
  url,
  profile,
  { offline = false, waitForOffline = false, afterPaint } = {},
) {
  const page = await context.newPage();
  try {
    await throttle(page, profile, offline);
    await page.goto(url);
    await page.waitForFunction(() => window.__bodyfit?.firstBodyMs, null, { timeout: 120_000 });
    const marks = await page.evaluate(() => ({ ...window.__bodyfit.marks }));
    afterPaint?.();
    if (waitForOffline)
      await page.evaluate(() =>
        Promise.race([
          new Promise((resolve) => setTimeout(resolve, 60_000)),
          (async () => {
            // Registered after the first full estimate; ready once installed and active.
            while (!navigator.serviceWorker?.controller) {
              await navigator.serviceWorker?.ready;
              await new Promise((resolve) => setTimeout(resolve, 100));
            }
          })(),
        ]),
      );
    return { painted: marks.painted, marks };
  } finally {
    await page.close();
  }
}

async function withBrowser(fn) {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-bench-"));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: kChromiumArgs,
    viewport: { width: 1280, height: 800 },
  });
  try {
    return await fn(context);
  } finally {
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
}

function assetName(p) {
  return p
    .replace(/^\//, "")
    .replace(/-[A-Za-z0-9_-]{8,}(\.[a-z0-9]+)$/, "-#$1")
    .replace(/^$/, "index.html");
}

function bytesTable(entries) {
  const rows = new Map();
  for (const e of entries) {
    const name = assetName(e.path);
    rows.set(name, (rows.get(name) ?? 0) + e.bytes);
  }
  return rows;
}

const floorDir = await buildFloor();
const appLog = byteLog();
const floorLog = byteLog();
const app = await startServer({ dir: kDistDir, onResponse: appLog.onResponse });
const floor = await startServer({ dir: floorDir, onResponse: floorLog.onResponse });
const results = [];
const firstVisitBytes = new Map();
let returnBytes = null;
try {
  for (const [name, profile] of profiles) {
    const samples = { floor: [], "first visit": [], "return visit": [], offline: [] };
    for (let i = 0; i < runs; i++) {
      await withBrowser(async (context) => {
        samples.floor.push((await visit(context, floor.url, profile)).painted);
        floorLog.take();
      });
      await withBrowser(async (context) => {
        appLog.take();
        let first = null;
        samples["first visit"].push(
          (
            await visit(context, app.url, profile, {
              waitForOffline: true,
              afterPaint: () => (first = appLog.take()),
            })
          ).painted,
        );
        appLog.take(); // the service worker's install: the build's other files
        if (i === 0) firstVisitBytes.set(name, first);
        samples["return visit"].push((await visit(context, app.url, profile)).painted);
        const again = appLog.take();
        if (i === 0 && name === profiles[0][0]) returnBytes = again;
        await context.setOffline(true);
        samples.offline.push((await visit(context, app.url, profile, { offline: true })).painted);
        await context.setOffline(false);
        appLog.take();
      });
    }
    results.push({ name, samples });
  }
} finally {
  await app.close();
  await floor.close();
  fs.rmSync(floorDir, { recursive: true, force: true });
}

console.log(
  `first body on screen, ms from navigation start (${os.cpus().length} cores, SwiftShader, ` +
    `medians of ${runs} runs, range in brackets)`,
);
console.log("| profile | floor | first visit | return visit | offline |");
console.log("| --- | --- | --- | --- | --- |");
for (const { name, samples } of results) {
  const cell = (xs) =>
    xs.some((x) => !Number.isFinite(x))
      ? "failed"
      : `${Math.round(median(xs))} (${Math.round(Math.min(...xs))}–${Math.round(Math.max(...xs))})`;
  console.log(
    `| ${name} | ${cell(samples.floor)} | ${cell(samples["first visit"])} | ` +
      `${cell(samples["return visit"])} | ${cell(samples.offline)} |`,
  );
}
const [firstProfile] = firstVisitBytes.keys();
if (firstProfile) {
  const rows = bytesTable(firstVisitBytes.get(firstProfile));
  const again = bytesTable(returnBytes ?? []);
  console.log(
    `\nbytes over the wire per asset (body bytes as sent: the precompressed copy the browser accepted, brotli in Chromium)`,
  );
  console.log("| asset | first visit | return visit |");
  console.log("| --- | --- | --- |");
  let total = 0,
    totalAgain = 0;
  for (const [asset, bytes] of [...rows].sort((a, b) => b[1] - a[1])) {
    total += bytes;
    totalAgain += again.get(asset) ?? 0;
    console.log(
      `| ${asset} | ${bytes.toLocaleString("en")} | ${(again.get(asset) ?? 0).toLocaleString("en")} |`,
    );
  }
  console.log(`| total | ${total.toLocaleString("en")} | ${totalAgain.toLocaleString("en")} |`);
}
