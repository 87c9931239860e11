// Shared by the browser tests: serve the built dist/ on 127.0.0.1, drive Debian's chromium
// (SwiftShader WebGL) through playwright-core, record everything that goes wrong in a page, wait
// for the app's states, and read pixels back from screenshots.
// BODYFIT_DIST=path overrides the folder under test.
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { startServer } from "../../tools/serve.mjs";

export const kRepoRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
export const kDistDir = path.resolve(process.env.BODYFIT_DIST ?? path.join(kRepoRoot, "dist"));
export const kResultsDir = path.join(kRepoRoot, "test-results");
export const kReadyTimeoutMs = 90_000; // SwiftShader compiles shaders slowly on a shared machine
export const kViewport = { width: 1280, height: 800 };
// Exactly the flags of docs/toolchain.md §4.
export const kChromiumArgs = [
  "--no-sandbox",
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  "--disable-dev-shm-usage",
  "--use-angle=swiftshader",
  "--enable-unsafe-swiftshader",
];

/**
 * Starts a server on dist/ and a browser; returns {server, context, close()}. `contextOptions`
 * go to playwright's context (e.g. a phone's viewport, hasTouch, isMobile).
 */
export async function startBrowser({ dir = kDistDir, contextOptions = {} } = {}) {
  assert.ok(
    fs.existsSync(path.join(kDistDir, "index.html")),
    `${kDistDir}/index.html not found: run \`npm run build\` first`,
  );
  const server = await startServer({ dir, port: 0 });
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-chromium-"));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: kChromiumArgs,
    viewport: kViewport,
    deviceScaleFactor: 1,
    acceptDownloads: true,
    // The build registers a service worker, and page.route cannot see the requests it makes:
    // tests that fake the network block it; tests/web/offline.test.mjs allows it.
    serviceWorkers: "block",
    ...contextOptions,
  });
  fs.mkdirSync(kResultsDir, { recursive: true });
  return {
    server,
    context,
    async close() {
      await context.close();
      await server.close();
      fs.rmSync(userDataDir, { recursive: true, force: true });
    },
  };
}

/** Opens url in a new page, recording everything that went wrong, until data-state leaves "loading". */
export async function openPage(context, url, { beforeGoto, settle = true } = {}) {
  const page = await context.newPage();
  const log = {
    consoleErrors: [],
    pageErrors: [],
    failedRequests: [],
    badResponses: [],
    externalRequests: [],
    requests: [],
  };
  page.on("console", (m) => m.type() === "error" && log.consoleErrors.push(m.text()));
  page.on("pageerror", (err) => log.pageErrors.push(String(err)));
  page.on("requestfailed", (r) => log.failedRequests.push(`${r.url()}: ${r.failure()?.errorText}`));
  page.on(
    "response",
    (r) => r.status() >= 400 && log.badResponses.push(`${r.status()} ${r.url()}`),
  );
  // Workers' requests (the wasm, in the estimator's worker) are reported by the context.
  const onRequest = (r) => {
    const u = new URL(r.url());
    if (u.protocol === "data:" || u.protocol === "blob:" || u.protocol === "about:") return;
    log.requests.push(r.url());
    if (u.hostname !== "127.0.0.1") log.externalRequests.push(r.url());
  };
  page.on("request", onRequest);
  page.on("worker", (worker) => {
    worker.on("console", (m) => m.type() === "error" && log.consoleErrors.push(m.text()));
  });
  await beforeGoto?.(page);
  await page.goto(url);
  if (settle) await waitForReady(page);
  return { page, log };
}

export async function waitForReady(page) {
  await page.waitForFunction(() => document.body.dataset.state !== "loading", null, {
    timeout: kReadyTimeoutMs,
  });
}

/** Waits until no estimate is pending and the body on screen is a full estimate. */
export async function waitForFullBody(page, { after = 0 } = {}) {
  await page.waitForFunction(
    (count) => {
      const h = window.__bodyfit;
      return h.pending === 0 && h.result?.stages === "full" && h.estimates > count;
    },
    after,
    { timeout: kReadyTimeoutMs },
  );
  return hookOf(page);
}

export function hookOf(page) {
  return page.evaluate(() => {
    const h = window.__bodyfit;
    return {
      state: h.state,
      error: h.error,
      sex: h.sex,
      vertexCount: h.vertexCount,
      triangleCount: h.triangleCount,
      firstBodyMs: h.firstBodyMs,
      timings: h.timings,
      wasmTimings: h.wasmTimings,
      estimates: h.estimates,
      pending: h.pending,
      restarts: h.restarts,
      result: h.result,
    };
  });
}

export function assertCleanLog(log) {
  assert.deepEqual(log.externalRequests, [], "requests to other origins");
  assert.deepEqual(log.pageErrors, [], "uncaught page errors");
  assert.deepEqual(log.consoleErrors, [], "console errors");
  assert.deepEqual(log.failedRequests, [], "failed requests");
  assert.deepEqual(log.badResponses, [], "HTTP error responses");
}

export function screenshotPath(name) {
  return path.join(kResultsDir, `${name}.png`);
}

/** Screenshot of the 3D view only (the canvas), saved under test-results/. */
export function shootViewport(page, name) {
  return page.locator("#viewport canvas").screenshot({ path: screenshotPath(name) });
}

export function shootPage(page, name) {
  return page.screenshot({ path: screenshotPath(name) });
}

/**
 * A blank page with `window.decodePng(base64)` → ImageData: the pixel helpers below decode their
 * PNGs there and analyse them in the page (no PNG decoder is needed in node).
 */
async function pngPage(context) {
  const page = await context.newPage();
  const install = page.evaluate(() => {
    window.decodePng = async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const canvas = document.createElement("canvas");
      Object.assign(canvas, { width: img.width, height: img.height });
      const ctx = canvas.getContext("2d", { willReadFrequently: true });
      ctx.drawImage(img, 0, 0);
      return ctx.getImageData(0, 0, img.width, img.height);
    };
  });
  await install.catch(async (err) => {
    await page.close();
    throw err;
  });
  return page;
}

/**
 * Decodes a PNG in a blank page and classifies its pixels. Background, grid and shadow are
 * neutral greys and the tape lines blue; the body is a warm skin tone, so "body" = clearly
 * coloured (chroma) with red above blue.
 */
export async function analysePng(context, png) {
  const page = await pngPage(context);
  try {
    return await page.evaluate(async (b64) => {
      const { data, width, height } = await window.decodePng(b64);
      let body = 0;
      let sum = 0;
      let sumSq = 0;
      const box = { minX: width, minY: height, maxX: -1, maxY: -1 };
      for (let y = 0; y < height; y++) {
        for (let x = 0; x < width; x++) {
          const i = 4 * (y * width + x);
          const [r, g, b] = [data[i], data[i + 1], data[i + 2]];
          if (Math.max(r, g, b) - Math.min(r, g, b) < 24 || r <= b) continue;
          body++;
          const luma = 0.2126 * r + 0.7152 * g + 0.0722 * b;
          sum += luma;
          sumSq += luma * luma;
          box.minX = Math.min(box.minX, x);
          box.maxX = Math.max(box.maxX, x);
          box.minY = Math.min(box.minY, y);
          box.maxY = Math.max(box.maxY, y);
        }
      }
      const mean = sum / Math.max(1, body);
      const std = Math.sqrt(Math.max(0, sumSq / Math.max(1, body) - mean * mean));
      return {
        width,
        height,
        bodyPixels: body,
        share: body / (width * height),
        box,
        lumaMean: mean,
        lumaStd: std,
      };
    }, png.toString("base64"));
  } finally {
    await page.close();
  }
}

/** Mean luma of the (2·half+1)² patch around each [x, y] of `points` in a PNG (inside it). */
export async function lumaPatches(context, png, points, half = 4) {
  const page = await pngPage(context);
  try {
    return await page.evaluate(
      async ([b64, pts, h]) => {
        const { data, width, height } = await window.decodePng(b64);
        return pts.map(([cx, cy]) => {
          let sum = 0;
          let n = 0;
          for (let y = Math.max(0, cy - h); y <= Math.min(height - 1, cy + h); y++)
            for (let x = Math.max(0, cx - h); x <= Math.min(width - 1, cx + h); x++) {
              const i = 4 * (y * width + x);
              sum += 0.2126 * data[i] + 0.7152 * data[i + 1] + 0.0722 * data[i + 2];
              n++;
            }
          return sum / n;
        });
      },
      [png.toString("base64"), points, half],
    );
  } finally {
    await page.close();
  }
}

/** Fraction of pixels that differ by more than `threshold` in any channel between two PNGs. */
export async function pixelDifference(context, pngA, pngB, threshold = 16) {
  const page = await pngPage(context);
  try {
    return await page.evaluate(
      async ([a, b, t]) => {
        const [x, y] = [await window.decodePng(a), await window.decodePng(b)];
        if (x.width !== y.width || x.height !== y.height) return 1;
        let differ = 0;
        for (let i = 0; i < x.data.length; i += 4) {
          for (let c = 0; c < 3; c++) {
            if (Math.abs(x.data[i + c] - y.data[i + c]) > t) {
              differ++;
              break;
            }
          }
        }
        return differ / (x.width * x.height);
      },
      [pngA.toString("base64"), pngB.toString("base64"), threshold],
    );
  } finally {
    await page.close();
  }
}
