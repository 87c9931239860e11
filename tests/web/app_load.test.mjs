// Loading the built app (dist/): the first body from the shipped model, lit and framed in the
// viewer, the network (own origin only, from the root and from a sub-path), a clean console, a
// failed model download with Retry, and the window resize. Screenshots go to test-results/.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import {
  startBrowser,
  openPage,
  waitForReady,
  waitForFullBody,
  hookOf,
  assertCleanLog,
  analysePng,
  lumaPatches,
  pixelDifference,
  shootPage,
  shootViewport,
  kDistDir,
} from "./helpers.mjs";
import { startServer } from "../../tools/serve.mjs";

const kSubPath = "nested/app/";

let browser;
let subPathServer;
let subPathRoot;

before(async () => {
  browser = await startBrowser();
  // The same build, copied one level deeper, must work unchanged from a sub-path.
  subPathRoot = fs.mkdtempSync(path.join(os.tmpdir(), "bodyfit-subpath-"));
  fs.cpSync(kDistDir, path.join(subPathRoot, kSubPath), { recursive: true });
  subPathServer = await startServer({ dir: subPathRoot, port: 0 });
});

after(async () => {
  await browser?.close();
  await subPathServer?.close();
  if (subPathRoot) fs.rmSync(subPathRoot, { recursive: true, force: true });
});

async function assertShowsBody(page, log) {
  const hook = await waitForFullBody(page);
  assert.equal(hook.state, "ready", `page state (error: ${JSON.stringify(hook.error)})`);
  assert.equal(await page.getAttribute("body", "data-state"), "ready");
  const modelVertices = await page.evaluate(() => window.__bodyfit.modelVertexCount);
  assert.ok(modelVertices > 0, "the model reports its vertex count");
  assert.equal(hook.vertexCount, modelVertices, "the body has the model's vertex count");
  assert.ok(hook.triangleCount > 0, "triangleCount");
  assert.ok(Number.isFinite(hook.firstBodyMs) && hook.firstBodyMs > 0, `firstBodyMs`);
  const status = await page.textContent("#status");
  assert.match(status, /Ready/);
  assert.match(status, /first body \d+(\.\d)? ms/);
  assert.match(status, /full \d+(\.\d)? ms/);
  assert.ok(await page.isHidden("#error"), "error panel hidden");
  assert.ok(await page.isHidden("#loading"), "loading panel hidden");
  assertCleanLog(log);
  return hook;
}

test("load and first body: lit, shaded, whole in frame on the floor grid, every measurement listed", async (t) => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    const hook = await assertShowsBody(page, log);
    const marks = await page.evaluate(() => window.__bodyfit.marks);
    t.diagnostic(
      `first body ${hook.firstBodyMs.toFixed(0)} ms after navigation start ` +
        `(milestones ${JSON.stringify(marks)}); first full update ` +
        `${hook.timings.full.map((x) => x.toFixed(1)).join(", ")} ms in the page, ` +
        `${hook.wasmTimings.full.map((x) => x.toFixed(1)).join(", ")} ms in the worker`,
    );
    await shootPage(page, "app-first-body");
    const viewportPng = await shootViewport(page, "app-first-body-viewport");
    const px = await analysePng(browser.context, viewportPng);
    t.diagnostic(`body pixels: ${(100 * px.share).toFixed(1)} %, box ${JSON.stringify(px.box)}`);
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
    // A soft shadow on the floor: just below the feet the floor is darker than the floor well to
    // the side on the same row. Headless Chromium draws with SwiftShader, so the page chose its
    // software path: no MSAA and the contact shadow instead of the shadow map (viewer.js).
    const rendering = await page.evaluate(() => window.__bodyfit.rendering);
    t.diagnostic(`rendering ${JSON.stringify(rendering)}`);
    assert.equal(rendering.software, true, "SwiftShader is recognised as a software renderer");
    assert.equal(rendering.shadow, "contact");
    const floorRow = Math.min(px.height - 6, px.box.maxY + 6);
    const [underFeet, beside] = await lumaPatches(browser.context, viewportPng, [
      [Math.round(centreX), floorRow],
      [Math.round(centreX - 0.4 * px.width), floorRow],
    ]);
    t.diagnostic(`floor luma under the feet ${underFeet.toFixed(1)}, beside ${beside.toFixed(1)}`);
    assert.ok(underFeet < beside - 12, "the floor under the body is in shadow");

    // Every measurement of the model has a row with a labelled slider and numeric field.
    const names = await page.evaluate(() => window.__bodyfit.measurementNames);
    assert.ok(names.length >= 20, `${names.length} measurements`);
    assert.equal(await page.locator(".row").count(), names.length);
    for (const group of ["Lengths and heights", "Girths", "Body mass"]) {
      assert.ok(await page.getByRole("heading", { name: group }).isVisible(), group);
    }
    assert.ok(await page.getByRole("slider", { name: "Waist circumference slider" }).isVisible());
    assert.ok(await page.getByRole("textbox", { name: "Waist circumference" }).isVisible());
    assert.ok(await page.getByRole("checkbox", { name: "Use Waist circumference" }).isChecked());

    // A new body, its tape lines and the fit summary arrive together and are drawn in one frame
    // (the viewer draws once per animation frame however many changes ask for it).
    // (Focusing the field highlights its tape: that frame is drawn before counting.)
    const framesDrawn = () =>
      page.evaluate(async () => {
        for (let i = 0; i < 3; i++) await new Promise((r) => requestAnimationFrame(r));
        return window.__bodyfit.rendering.framesDrawn;
      });
    const waistField = page.getByRole("textbox", { name: "Waist circumference" });
    await waistField.fill("75");
    const drawnBefore = await framesDrawn();
    const estimatesBefore = (await hookOf(page)).estimates;
    await waistField.press("Enter");
    await waitForFullBody(page, { after: estimatesBefore });
    const drawn = await framesDrawn();
    assert.equal(drawn - drawnBefore, 1, "frames drawn for one new body");

    // The view buttons move the camera; the body stays in frame.
    await page.getByRole("button", { name: "Side" }).click();
    const side = await analysePng(browser.context, await shootViewport(page, "app-side-view"));
    assert.ok(side.share > 0.02, "body visible from the side");
    assert.ok(side.box.maxX - side.box.minX < px.box.maxX - px.box.minX, "narrower from the side");

    // The tape lines can be hidden and shown again.
    await page.getByRole("button", { name: "Front" }).click();
    const withTapes = await shootViewport(page, "app-front-tapes");
    await page.getByRole("checkbox", { name: "Tape lines" }).uncheck();
    const withoutTapes = await shootViewport(page, "app-front-no-tapes");
    const tapePixels = await pixelDifference(browser.context, withTapes, withoutTapes);
    assert.ok(tapePixels > 0.001, `hiding the tapes changed ${(100 * tapePixels).toFixed(3)} %`);
    assert.match(page.url(), /tapes=0/);
    await page.getByRole("checkbox", { name: "Tape lines" }).check();

    // Resizing the window resizes the drawing buffer.
    await page.setViewportSize({ width: 700, height: 640 });
    await page.waitForFunction(() => {
      const c = document.querySelector("#viewport canvas");
      return c.width === c.clientWidth && c.height === c.clientHeight && c.width <= 700;
    });
    await shootPage(page, "app-narrow-window");
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("the same build works from a sub-path and asks nothing of other origins", async () => {
  const url = new URL(kSubPath, subPathServer.url).href;
  const { page, log } = await openPage(browser.context, url);
  try {
    await assertShowsBody(page, log);
    const outside = log.requests.filter((r) => !r.startsWith(url));
    assert.deepEqual(outside, [], "requests outside the sub-path");
    assert.ok(
      log.requests.some((r) => r.endsWith(".wasm")),
      "the .wasm was fetched",
    );
    assert.ok(
      log.requests.some((r) => /\/models\/female-[\w-]{8,}\.bfmodel$/.test(r)),
      "the model was fetched from the app's own folder",
    );
  } finally {
    await page.close();
  }
});

test("a missing or broken model shows an error with Retry, and Retry recovers", async () => {
  let mode = "missing";
  const { page, log } = await openPage(browser.context, browser.server.url, {
    beforeGoto: (p) =>
      p.route("**/*.bfmodel", (route) => {
        if (mode === "missing") return route.fulfill({ status: 404, body: "Not Found" });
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
    await expectError("Io");
    await shootPage(page, "app-model-missing");

    mode = "garbage";
    await page.click("#retry");
    await waitForReady(page);
    await expectError("ModelFormat");

    mode = "real";
    log.consoleErrors.length = 0; // the failures above were logged on purpose
    log.badResponses.length = 0;
    await page.click("#retry");
    await waitForReady(page);
    await assertShowsBody(page, log);
  } finally {
    await page.close();
  }
});

test("runs under a strict Content-Security-Policy: no eval, nothing from other origins", async () => {
  // 'wasm-unsafe-eval' allows compiling WebAssembly only; JavaScript eval and new Function stay
  // forbidden, and every fetch, script, worker and style must come from the page's own origin.
  const csp = [
    "default-src 'self'",
    "script-src 'self' 'wasm-unsafe-eval'",
    "worker-src 'self'",
    "connect-src 'self'",
    "img-src 'self' data: blob:",
    "style-src 'self'",
    "object-src 'none'",
    "base-uri 'self'",
  ].join("; ");
  const { page, log } = await openPage(browser.context, browser.server.url, {
    beforeGoto: (p) =>
      p.route(/\/(index\.html)?(#.*)?$/, async (route) => {
        const response = await route.fetch();
        await route.fulfill({
          response,
          headers: { ...response.headers(), "content-security-policy": csp },
        });
      }),
  });
  try {
    await assertShowsBody(page, log);
    // The policy is in force: a string timer (compiled later by the page, not by the test
    // driver) is refused, and the refusal is reported as a violation.
    const evalBlocked = await page.evaluate(async () => {
      let violation = false;
      document.addEventListener("securitypolicyviolation", () => (violation = true));
      window.__stringTimerRan = false;
      setTimeout("window.__stringTimerRan = true", 0);
      await new Promise((resolve) => setTimeout(resolve, 200));
      return violation && !window.__stringTimerRan;
    });
    assert.equal(evalBlocked, true, "eval is blocked by the policy");
  } finally {
    await page.close();
  }
});

test("a failed switch to the other model keeps the body and offers Retry", async () => {
  let failMale = true;
  const { page, log } = await openPage(browser.context, browser.server.url, {
    beforeGoto: (p) =>
      p.route("**/male-*.bfmodel", (route) =>
        failMale && !/\/female-[^/]*\.bfmodel$/.test(route.request().url())
          ? route.fulfill({ status: 404, body: "Not Found" })
          : route.continue(),
      ),
  });
  try {
    const before = await waitForFullBody(page);
    await page.getByText("Male", { exact: true }).click();
    await page.waitForSelector("#notice:not([hidden])");
    assert.match(await page.textContent("#notice-text"), /could not be downloaded/);
    assert.ok(await page.getByRole("radio", { name: "Female" }).isChecked(), "back on Female");
    const hook = await hookOf(page);
    assert.equal(hook.sex, "female");
    assert.equal(hook.estimates, before.estimates, "the body stays");
    await shootPage(page, "app-switch-failed");

    failMale = false;
    log.consoleErrors.length = 0; // the 404 above, on purpose
    log.badResponses.length = 0;
    await page.click("#notice-retry");
    await page.waitForFunction(() => window.__bodyfit.sex === "male");
    await waitForFullBody(page, { after: before.estimates });
    assert.ok(await page.getByRole("radio", { name: "Male", exact: true }).isChecked());
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});
