// First light: the built page (dist/) loads the wasm module and the default body and draws it.
// Serves dist/ on 127.0.0.1 (at / and under a sub-path), drives Debian's chromium (SwiftShader
// WebGL) through playwright-core, checks the page's state, its network and console, and the
// screenshot's pixels. Run `npm run build` first; then `node --test tests/web/`.
// BODYFIT_DIST=path overrides the folder under test.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { startServer } from "../../tools/serve.mjs";

const kRepoRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const kDistDir = path.resolve(process.env.BODYFIT_DIST ?? path.join(kRepoRoot, "dist"));
const kResultsDir = path.join(kRepoRoot, "test-results");
const kExpectedVertexCount = 13380;
const kReadyTimeoutMs = 60_000; // SwiftShader compiles shaders slowly on a shared machine
const kViewport = { width: 960, height: 720 };
const kSubPath = "nested/app/";
// Exactly the flags of docs TOOLCHAIN.md, "Headless browser tests".
const kChromiumArgs = [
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

let rootServer;
let subPathServer;
let context;
let userDataDir;
let subPathRoot;

before(async () => {
  assert.ok(
    fs.existsSync(path.join(kDistDir, "index.html")),
    `${kDistDir}/index.html not found: run \`npm run build\` first`,
  );
  rootServer = await startServer({ dir: kDistDir, port: 0 });
  // The same build, copied one level deeper, must work unchanged from a sub-path.
  subPathRoot = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-subpath-"));
  fs.cpSync(kDistDir, path.join(subPathRoot, kSubPath), { recursive: true });
  subPathServer = await startServer({ dir: subPathRoot, port: 0 });

  userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-chromium-"));
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: "/usr/bin/chromium",
    headless: true,
    args: kChromiumArgs,
    viewport: kViewport,
    deviceScaleFactor: 1,
  });
  fs.mkdirSync(kResultsDir, { recursive: true });
});

after(async () => {
  await context?.close();
  await rootServer?.close();
  await subPathServer?.close();
  for (const dir of [userDataDir, subPathRoot]) {
    if (dir) fs.rmSync(dir, { recursive: true, force: true });
  }
});

/** Opens url in a new page, recording everything that went wrong, until data-state leaves "loading". */
async function openPage(url, { beforeGoto } = {}) {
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
  page.on("request", (r) => {
    const u = new URL(r.url());
    if (u.protocol === "data:" || u.protocol === "blob:" || u.protocol === "about:") return;
    log.requests.push(r.url());
    if (u.hostname !== "127.0.0.1") log.externalRequests.push(r.url());
  });
  await beforeGoto?.(page);
  await page.goto(url);
  await waitForSettled(page);
  return { page, log };
}

async function waitForSettled(page) {
  await page.waitForFunction(() => document.body.dataset.state !== "loading", null, {
    timeout: kReadyTimeoutMs,
  });
}

function hookOf(page) {
  return page.evaluate(() => {
    const { state, vertexCount, triangleCount, loadMs, version, error } = window.__bodyfit;
    return { state, vertexCount, triangleCount, loadMs, version, error };
  });
}

function assertCleanLog(log) {
  assert.deepEqual(log.externalRequests, [], "requests to other origins");
  assert.deepEqual(log.pageErrors, [], "uncaught page errors");
  assert.deepEqual(log.consoleErrors, [], "console errors");
  assert.deepEqual(log.failedRequests, [], "failed requests");
  assert.deepEqual(log.badResponses, [], "HTTP error responses");
}

async function assertShowsBody(page, log) {
  const hook = await hookOf(page);
  assert.equal(hook.state, "ready", `page state (error: ${JSON.stringify(hook.error)})`);
  assert.equal(await page.getAttribute("body", "data-state"), "ready");
  assert.equal(hook.vertexCount, kExpectedVertexCount, "vertexCount");
  assert.ok(hook.triangleCount > 0, "triangleCount");
  assert.ok(Number.isFinite(hook.loadMs) && hook.loadMs >= 0, `loadMs = ${hook.loadMs}`);
  assert.match(await page.textContent("#status"), /13,380 vertices/);
  assert.match(await page.textContent("#status"), /\d+ ms/);
  assert.ok(await page.isHidden("#error"), "error panel hidden");
  assert.ok(await page.isHidden("#loading"), "loading panel hidden");
  assertCleanLog(log);
}

/**
 * Decodes a PNG in a blank page and classifies its pixels. Background and grid are neutral greys;
 * the body is a warm skin tone, so "body" = clearly coloured (chroma) and not background.
 */
async function analysePng(png) {
  const page = await context.newPage();
  try {
    return await page.evaluate(async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const { width, height } = img;
      const canvas = document.createElement("canvas");
      Object.assign(canvas, { width, height });
      const ctx = canvas.getContext("2d", { willReadFrequently: true });
      ctx.drawImage(img, 0, 0);
      const { data } = ctx.getImageData(0, 0, width, height);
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
      return { width, height, share: body / (width * height), box, lumaMean: mean, lumaStd: std };
    }, png.toString("base64"));
  } finally {
    await page.close();
  }
}

test("first light: the default body is shown, lit, whole in frame, on a grid", async (t) => {
  const { page, log } = await openPage(rootServer.url);
  try {
    await assertShowsBody(page, log);
    const png = await page.screenshot({ path: path.join(kResultsDir, "first-light.png") });
    const px = await analysePng(png);
    t.diagnostic(`body pixels: ${(100 * px.share).toFixed(1)} %, box ${JSON.stringify(px.box)}`);
    assert.equal(px.width, kViewport.width);
    assert.ok(px.share > 0.03 && px.share < 0.6, `body covers ${(100 * px.share).toFixed(1)} %`);
    // Whole in frame: the body's pixels stay clear of every edge.
    const margin = 4;
    assert.ok(px.box.minX > margin && px.box.minY > margin, `body box ${JSON.stringify(px.box)}`);
    assert.ok(px.box.maxX < px.width - margin && px.box.maxY < px.height - margin);
    // Framed: it spans a good part of the height, roughly centred horizontally.
    assert.ok(px.box.maxY - px.box.minY > 0.6 * px.height, "body fills the height");
    const centreX = (px.box.minX + px.box.maxX) / 2;
    assert.ok(Math.abs(centreX - px.width / 2) < 0.15 * px.width, `body centre x ${centreX}`);
    // Lit and shaded, not a flat silhouette.
    assert.ok(px.lumaStd > 8, `body luma std ${px.lumaStd.toFixed(1)}`);

    // Resizing the window resizes the drawing buffer.
    await page.setViewportSize({ width: 500, height: 640 });
    await page.waitForFunction(() => document.querySelector("#viewport canvas").width === 500);
    assert.equal(await page.evaluate(() => document.querySelector("#viewport canvas").height), 640);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("the same build works from a sub-path", async () => {
  const url = new URL(kSubPath, subPathServer.url).href;
  const { page, log } = await openPage(url);
  try {
    await assertShowsBody(page, log);
    const outside = log.requests.filter((r) => !r.startsWith(url));
    assert.deepEqual(outside, [], "requests outside the sub-path");
    assert.ok(
      log.requests.some((r) => r.endsWith(".wasm")),
      "the .wasm was fetched",
    );
    assert.ok(
      log.requests.some((r) => r.endsWith(".bfm")),
      "the .bfm was fetched",
    );
  } finally {
    await page.close();
  }
});

test("a broken or missing asset shows an error with Retry, and Retry recovers", async () => {
  let mode = "abort";
  const { page, log } = await openPage(rootServer.url, {
    beforeGoto: (p) =>
      p.route("**/*.bfm", (route) => {
        if (mode === "abort") return route.abort("connectionrefused");
        if (mode === "garbage") return route.fulfill({ status: 200, body: "not a body model" });
        return route.continue();
      }),
  });
  try {
    const expectError = async (code) => {
      const hook = await hookOf(page);
      assert.equal(hook.state, "error");
      assert.equal(hook.error?.code, code);
      assert.ok(await page.isVisible("#error"), "error panel visible");
      assert.ok(await page.isVisible("#retry"), "retry button visible");
      assert.ok((await page.textContent("#error-message")).length > 10, "error message shown");
    };
    await expectError("AssetFetch");
    await page.screenshot({ path: path.join(kResultsDir, "first-light-error.png") });

    mode = "garbage";
    await page.click("#retry");
    await waitForSettled(page);
    await expectError("ModelFormat");

    mode = "real";
    log.consoleErrors.length = 0; // the two failures above were logged on purpose
    log.failedRequests.length = 0;
    await page.click("#retry");
    await waitForSettled(page);
    await assertShowsBody(page, log);
  } finally {
    await page.close();
  }
});
