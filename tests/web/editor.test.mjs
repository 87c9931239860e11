// The measurement editor against the real estimator: a girth changed by its label moves the body
// and the achieved value follows within the ISO 20685-1 allowance; dragging runs linear estimates
// and the release a full one; a measurement left out shows its prediction; cm ⇄ in round trip;
// invalid entries are refused next to the field and the body stays; the URL reopens the same body.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import {
  startBrowser,
  openPage,
  waitForFullBody,
  hookOf,
  assertCleanLog,
  pixelDifference,
  shootPage,
  shootViewport,
} from "./helpers.mjs";

let browser;

before(async () => {
  browser = await startBrowser();
});

after(async () => {
  await browser?.close();
});

async function openApp(hash = "") {
  const opened = await openPage(browser.context, browser.server.url + hash);
  await waitForFullBody(opened.page);
  return opened;
}

function allowanceOf(page, name) {
  return page.evaluate(
    (n) => window.__bodyfit.measurementInfo().find((m) => m.name === n).allowance,
    name,
  );
}

test("change a girth by its label: the body changes and the achieved value follows", async (t) => {
  const { page, log } = await openApp();
  try {
    const before = await hookOf(page);
    const startPng = await shootViewport(page, "editor-waist-before");
    const field = page.getByRole("textbox", { name: "Waist circumference" });
    const target = 1050; // mm: well above the population mean, well inside the range
    await field.fill((target / 10).toFixed(1));
    await field.press("Enter");
    const after = await waitForFullBody(page, { after: before.estimates });
    const allowance = await allowanceOf(page, "waist_circumference");
    const achieved = after.result.achieved.waist_circumference;
    t.diagnostic(
      `waist requested ${target} mm, achieved ${achieved.toFixed(2)} mm (±${allowance})`,
    );
    assert.equal(after.result.requested.waist_circumference, target);
    assert.ok(Math.abs(achieved - target) <= allowance, `achieved ${achieved} for ${target}`);
    // The row says so, coloured as within the allowance.
    const row = page.locator('.row[data-name="waist_circumference"]');
    assert.equal(await row.getAttribute("data-fit"), "within");
    assert.match(await row.locator(".fit").textContent(), /achieved 10[45]\.\d cm/);
    // The body on screen changed.
    const endPng = await shootViewport(page, "editor-waist-after");
    await shootPage(page, "editor-waist-after-page");
    const changed = await pixelDifference(browser.context, startPng, endPng);
    t.diagnostic(`pixels changed: ${(100 * changed).toFixed(2)} %`);
    assert.ok(changed > 0.002, `only ${(100 * changed).toFixed(3)} % of the pixels changed`);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("dragging a slider runs linear estimates; the release runs the full one", async (t) => {
  const { page, log } = await openApp();
  try {
    const before = await hookOf(page);
    const slider = page.getByRole("slider", { name: "Hip circumference slider" });
    await slider.scrollIntoViewIfNeeded();
    const box = await slider.boundingBox();
    const y = box.y + box.height / 2;
    await page.mouse.move(box.x + box.width * 0.5, y);
    await page.mouse.down();
    for (let i = 1; i <= 12; i++) {
      await page.mouse.move(box.x + box.width * (0.5 + i * 0.02), y);
      await page.waitForTimeout(30);
    }
    await page.mouse.up();
    const after = await waitForFullBody(page, { after: before.estimates });
    const linearRuns = after.timings.linear.length - before.timings.linear.length;
    const median = (a) => [...a].sort((x, y) => x - y)[Math.floor(a.length / 2)]?.toFixed(1);
    t.diagnostic(
      `${linearRuns} linear estimates while dragging; median round trip in the page: linear ` +
        `${median(after.timings.linear)} ms, full ${median(after.timings.full)} ms; in the worker: ` +
        `linear ${median(after.wasmTimings.linear)} ms, full ${median(after.wasmTimings.full)} ms`,
    );
    assert.ok(linearRuns >= 1, "at least one linear estimate during the drag");
    const requested = after.result.requested.hip_circumference;
    assert.ok(requested > before.result.requested.hip_circumference, "hips grew");
    const allowance = await allowanceOf(page, "hip_circumference");
    assert.ok(Math.abs(after.result.achieved.hip_circumference - requested) <= allowance);
    // Keyboard: the slider is a native range input; arrows step it and commit.
    await slider.focus();
    const count = (await hookOf(page)).estimates;
    await page.keyboard.press("ArrowLeft");
    await waitForFullBody(page, { after: count });
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("leave a measurement out: it shows the model's prediction with its spread", async () => {
  const { page, log } = await openApp();
  try {
    const before = await hookOf(page);
    assert.ok("hip_circumference" in before.result.requested);
    await page.getByRole("checkbox", { name: "Use Hip circumference" }).uncheck();
    const after = await waitForFullBody(page, { after: before.estimates });
    assert.ok(!("hip_circumference" in after.result.requested), "no longer requested");
    const p = after.result.predicted.hip_circumference;
    assert.ok(p && p.mean > 700 && p.mean < 1500 && p.sd > 0, `prediction ${JSON.stringify(p)}`);
    const fit = page.locator('.row[data-name="hip_circumference"] .fit');
    const expected = `predicted ${(p.mean / 10).toFixed(1)} ± ${(p.sd / 10).toFixed(1)} cm`;
    assert.equal((await fit.textContent()).trim(), expected);
    await page.getByRole("textbox", { name: "Hip circumference" }).focus(); // its tape is drawn
    await shootPage(page, "editor-hip-left-out");
    // Typing a value includes it again.
    await page.getByRole("textbox", { name: "Hip circumference" }).fill("100");
    await page.getByRole("textbox", { name: "Hip circumference" }).press("Enter");
    const again = await waitForFullBody(page, { after: after.estimates });
    assert.equal(again.result.requested.hip_circumference, 1000);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("units: cm ⇄ in and kg ⇄ lb round trip without changing the body", async () => {
  const { page, log } = await openApp();
  try {
    const fields = () =>
      page.$$eval(".row .value", (inputs) =>
        Object.fromEntries(inputs.map((i) => [i.closest(".row").dataset.name, i.value])),
      );
    const units = () =>
      page.$$eval(".row .unit", (spans) => [...new Set(spans.map((s) => s.textContent))].sort());
    const metric = await fields();
    const before = await hookOf(page);
    assert.deepEqual(await units(), ["cm", "kg"]);

    await page.getByText("in · lb").click();
    assert.deepEqual(await units(), ["in", "lb"]);
    const imperial = await fields();
    const stature = before.result.requested.stature;
    assert.equal(imperial.stature, (stature / 25.4).toFixed(1));
    const mass = before.result.requested.body_mass;
    assert.equal(imperial.body_mass, (mass / 0.45359237).toFixed(1));
    assert.match(page.url(), /units=imperial/);
    await shootPage(page, "editor-imperial");

    await page.getByText("cm · kg").click();
    assert.deepEqual(await fields(), metric, "the same numbers after the round trip");
    const after = await hookOf(page);
    assert.equal(after.estimates, before.estimates, "switching units does not re-estimate");
    assert.deepEqual(after.result.requested, before.result.requested);

    // A value typed in inches is stored in mm.
    await page.getByText("in · lb").click();
    await page.getByRole("textbox", { name: "Stature" }).fill("70");
    await page.getByRole("textbox", { name: "Stature" }).press("Enter");
    const typed = await waitForFullBody(page, { after: after.estimates });
    assert.ok(Math.abs(typed.result.requested.stature - 1778) < 1e-9);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("an invalid value shows an error with the allowed range; nothing is sent, the body stays", async () => {
  const { page, log } = await openApp();
  try {
    const before = await hookOf(page);
    const field = page.getByRole("textbox", { name: "Chest circumference" });
    await field.focus(); // its tape is highlighted from here on: part of both screenshots
    const startPng = await shootViewport(page, "editor-invalid-before");
    const error = page.locator("#error-chest-circumference");
    for (const text of ["abc", "-5", "500", "", "1e999", "9..5"]) {
      await field.fill(text);
      await field.press("Enter");
      assert.ok(await error.isVisible(), `error shown for "${text}"`);
      assert.match(await error.textContent(), /\d+\.\d–\d+\.\d cm/, "names the allowed range");
      assert.equal(await field.getAttribute("aria-invalid"), "true");
    }
    await shootPage(page, "editor-invalid");
    await page.waitForTimeout(300);
    const after = await hookOf(page);
    assert.equal(after.estimates, before.estimates, "no estimate ran");
    assert.equal(after.pending, 0);
    assert.deepEqual(after.result.requested, before.result.requested);
    const samePng = await shootViewport(page, "editor-invalid-after");
    assert.ok((await pixelDifference(browser.context, startPng, samePng)) < 0.001, "body stays");
    // A valid value clears the error.
    await field.fill("95");
    await field.press("Enter");
    await waitForFullBody(page, { after: after.estimates });
    assert.ok(await error.isHidden());
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("the URL holds the state: a copied link reopens the same body", async () => {
  const { page, log } = await openApp();
  let second;
  try {
    await page.getByText("Male", { exact: true }).click();
    await page.waitForFunction(() => window.__bodyfit.sex === "male");
    let hook = await waitForFullBody(page);
    await page.getByRole("textbox", { name: "Waist circumference" }).fill("91.5");
    await page.getByRole("textbox", { name: "Waist circumference" }).press("Enter");
    hook = await waitForFullBody(page, { after: hook.estimates });
    await page.getByRole("checkbox", { name: "Use Body mass" }).uncheck();
    hook = await waitForFullBody(page, { after: hook.estimates });
    await page.getByText("in · lb").click();
    await page.getByRole("button", { name: "Copy link" }).click();
    // Copied, or (no clipboard permission) told how to copy it by hand.
    await page.waitForFunction(() => document.getElementById("copy-feedback").textContent !== "");
    const url = page.url();
    assert.match(url, /sex=male/);
    assert.match(url, /waist_circumference:915/);

    second = await openPage(browser.context, url);
    const reopened = await waitForFullBody(second.page);
    assert.equal(reopened.sex, "male");
    assert.deepEqual(reopened.result.requested, hook.result.requested);
    assert.ok(!("body_mass" in reopened.result.requested));
    assert.equal(
      await second.page.getByRole("textbox", { name: "Waist circumference" }).inputValue(),
      (915 / 25.4).toFixed(1),
    );
    assert.ok(await second.page.getByRole("radio", { name: "in · lb" }).isChecked());
    await shootPage(second.page, "editor-url-reopened");

    // A link pasted into the address bar of the open page (only the fragment changes).
    const count = reopened.estimates;
    await second.page.evaluate(() => {
      location.hash = "#sex=male&units=metric&m=stature:1800,chest_circumference:1000";
    });
    const pasted = await waitForFullBody(second.page, { after: count });
    assert.deepEqual(pasted.result.requested, { stature: 1800, chest_circumference: 1000 });

    // A link with rubbish in it says what it ignored and shows the rest.
    const bad = await openPage(
      browser.context,
      `${browser.server.url}#sex=female&m=stature:1700,nonsense:5,waist_circumference:99999`,
    );
    const badHook = await waitForFullBody(bad.page);
    assert.deepEqual(Object.keys(badHook.result.requested), ["stature"]);
    assert.match(await bad.page.textContent("#notice"), /nonsense/);
    assertCleanLog(bad.log);
    await bad.page.close();
    assertCleanLog(log);
    assertCleanLog(second.log);
  } finally {
    await page.close();
    await second?.page.close();
  }
});

test("presets set a few key measurements from the model's population; Reset returns", async () => {
  const { page, log } = await openApp();
  try {
    const info = await page.evaluate(() => window.__bodyfit.measurementInfo());
    const stature = info.find((m) => m.name === "stature");
    let hook = await hookOf(page);
    const average = hook.result.requested;
    assert.ok(Math.abs(average.stature - stature.populationMean) < 0.01, "average: the mean");

    await page.getByRole("button", { name: "Tall" }).click();
    hook = await waitForFullBody(page, { after: hook.estimates });
    const z = (hook.result.requested.stature - stature.populationMean) / stature.populationSd;
    assert.ok(z > 1.5, `tall is ${z.toFixed(2)} SD above the mean`);
    assert.ok(Object.keys(hook.result.predicted).length > 10, "the rest is predicted");

    await page.getByRole("button", { name: "Plus size" }).click();
    hook = await waitForFullBody(page, { after: hook.estimates });
    assert.ok(hook.result.requested.waist_circumference > average.waist_circumference);
    await shootPage(page, "editor-preset-plus");

    await page.getByRole("button", { name: "Reset" }).click();
    hook = await waitForFullBody(page, { after: hook.estimates });
    assert.deepEqual(hook.result.requested, average);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});
