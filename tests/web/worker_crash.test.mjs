// Worker crash recovery: the estimator's wasm module traps (the worker protocol's crashForTesting,
// sent through the page's test hook, as a real WebAssembly.RuntimeError would), the page says so
// in plain words with a Retry, keeps the body and the measurements, and Retry brings the live
// body back from the restarted worker.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import {
  startBrowser,
  openPage,
  waitForFullBody,
  hookOf,
  assertCleanLog,
  shootPage,
} from "./helpers.mjs";

let browser;

before(async () => {
  browser = await startBrowser();
});

after(async () => {
  await browser?.close();
});

test("a crashed worker shows a message and Retry; the restarted worker computes the body", async () => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    let before = await waitForFullBody(page);
    const field = page.getByRole("textbox", { name: "Chest circumference" });
    await field.fill("101");
    await field.press("Enter");
    before = await waitForFullBody(page, { after: before.estimates });
    // The module traps with an estimate of this body right behind the trap.
    assert.equal(await page.evaluate(() => window.__bodyfit.crashWorkerForTesting()), true);
    await page.waitForSelector("#notice:not([hidden])");
    await page.waitForFunction(() => window.__bodyfit.pending === 0);
    const crashed = await hookOf(page);
    assert.equal(crashed.error?.code, "WorkerCrashed");
    assert.match(await page.textContent("#notice-text"), /crashed and was restarted/);
    assert.ok(await page.isVisible("#notice-retry"), "Retry offered");
    assert.equal(crashed.state, "ready", "the page itself stays usable");
    assert.equal(crashed.estimates, before.estimates, "the old body stays on screen");
    assert.equal(Number(await field.inputValue()), 101, "the measurement is kept");
    await shootPage(page, "worker-crash-notice");

    await page.waitForFunction(() => window.__bodyfit.restarts >= 1);
    await page.click("#notice-retry");
    const recovered = await waitForFullBody(page, { after: crashed.estimates });
    assert.ok(recovered.restarts >= 1, "the worker was restarted");
    assert.equal(recovered.result.requested.chest_circumference, 1010);
    assert.ok(await page.isHidden("#notice"), "notice gone");
    await shootPage(page, "worker-crash-recovered");
    // The crash was reported on purpose as a warning, never as a console error.
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("two crashes in a row: Retry starts a fresh worker and the body comes back", async () => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    let hook = await waitForFullBody(page);
    for (let i = 1; i <= 2; i++) {
      await page.waitForFunction(() => window.__bodyfit.pending === 0);
      await page.evaluate(() => window.__bodyfit.crashWorkerForTesting());
      await page.waitForSelector("#notice:not([hidden])");
      // The next trap must meet a running worker, not one still restarting.
      await page.waitForFunction((n) => window.__bodyfit.restartsCompleted >= n, i);
    }
    hook = await hookOf(page);
    assert.equal(hook.error?.code, "WorkerCrashed");
    await page.click("#notice-retry");
    const recovered = await waitForFullBody(page, { after: hook.estimates });
    assert.equal(recovered.restarts, 0, "a new worker, not a restarted one");
    assert.equal(recovered.state, "ready");
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});
