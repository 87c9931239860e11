// Accessibility of the app: axe-core finds no serious or critical violation (desktop and phone,
// with a notice, a focused row, imperial units, the error panel); Tab reaches every control in
// order with a visible focus ring and no trap; a keyboard-only flow (units, a stepper, a view,
// turn and zoom, an export); the steppers change values and re-estimate; turn and zoom move the
// camera as a drag and a pinch would; verdicts carry a word and a symbol, not colour alone; in
// forced colours the chosen switch option still stands out.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import {
  startBrowser,
  openPage,
  waitForReady,
  waitForFullBody,
  hookOf,
  assertCleanLog,
  shootPage,
} from "./helpers.mjs";
import { kPhones, probe, tabWalk, runAxe, summariseAxe, seriousViolations } from "./layout.mjs";

// A body nobody has: the estimator cannot meet every one of these within its allowance. Three of
// them are outside the model's range, so the link also raises a notice.
const kInconsistentLink =
  "#m=chest_circumference:760,waist_circumference:1200,hip_circumference:860,body_mass:48," +
  "thigh_circumference:700,neck_circumference:420,stature:1450,shoulder_breadth:450," +
  "wrist_circumference:200,ankle_circumference:180";

let browser;
let phone;

before(async () => {
  browser = await startBrowser();
  phone = await startBrowser({
    contextOptions: { viewport: kPhones[0], hasTouch: true, isMobile: true },
  });
});

after(async () => {
  await browser?.close();
  await phone?.close();
});

async function openApp(hash = "", context = browser.context, url = browser.server.url) {
  const opened = await openPage(context, url + hash);
  await waitForFullBody(opened.page);
  return opened;
}

async function assertAxeClean(t, page, name) {
  const { version, violations } = await runAxe(page, name);
  t.diagnostic(
    `axe-core ${version} on ${name}: ${violations.length} violation(s)` +
      (violations.length ? `: ${summariseAxe(violations).join("; ")}` : ""),
  );
  assert.deepEqual(
    summariseAxe(seriousViolations(violations)),
    [],
    `serious or critical (${name})`,
  );
}

test("axe-core: no serious or critical violation, desktop and phone, in every state", async (t) => {
  {
    const { page, log } = await openApp();
    try {
      await assertAxeClean(t, page, "app-desktop");
      await page.getByRole("textbox", { name: "Waist circumference" }).focus(); // its caption shows
      await assertAxeClean(t, page, "app-desktop-focused-row");
      await page.getByText("in · lb").click();
      await assertAxeClean(t, page, "app-desktop-imperial");
      assertCleanLog(log);
    } finally {
      await page.close();
    }
  }
  {
    const { page } = await openApp(kInconsistentLink);
    try {
      assert.ok(await page.isVisible("#notice"), "the link's ignored values are reported");
      await assertAxeClean(t, page, "app-desktop-notice-and-verdicts");
    } finally {
      await page.close();
    }
  }
  {
    const { page } = await openPage(browser.context, browser.server.url, {
      beforeGoto: (p) =>
        p.route("**/*.bfmodel", (route) => route.fulfill({ status: 404, body: "Not Found" })),
    });
    try {
      await waitForReady(page);
      assert.equal(await page.getAttribute("body", "data-state"), "error");
      await assertAxeClean(t, page, "app-desktop-error");
    } finally {
      await page.close();
    }
  }
  for (const viewport of kPhones) {
    const { page, log } = await openApp("", phone.context, phone.server.url);
    try {
      await page.setViewportSize(viewport);
      await assertAxeClean(t, page, `app-phone-${viewport.width}x${viewport.height}`);
      assertCleanLog(log);
    } finally {
      await page.close();
    }
  }
});

test("keyboard: Tab reaches every control in order, each with a visible focus ring, no trap", async (t) => {
  const { page, log } = await openApp();
  try {
    const { stops, visited } = await tabWalk(page);
    t.diagnostic(`${stops.length} tab stops; first ${stops[0].what}, last ${stops.at(-1).what}`);
    assert.deepEqual(
      visited.map((v) => v.what),
      stops.map((s) => s.what),
      "every stop once, in document order, and then out of the page",
    );
    const noRing = [];
    for (const v of visited) {
      const blurred = stops[v.index].blurred;
      const changed =
        v.style.outline !== blurred.outline || v.style.boxShadow !== blurred.boxShadow;
      const ring = v.style.outline !== "none" || v.style.boxShadow !== "none";
      if (!changed || !ring) noRing.push(`${v.what}: ${JSON.stringify(v.style)}`);
    }
    assert.deepEqual(noRing, [], "focused controls without a visible change");
    const covered = visited.filter((v) => !v.visible).map((v) => v.what);
    assert.deepEqual(covered, [], "focused controls covered by something else");
    // Shift+Tab goes back.
    await page.keyboard.press("Shift+Tab");
    const back = await probe(page, "focused");
    assert.equal(
      back?.what,
      stops.at(-1).what,
      "Shift+Tab from outside returns to the last control",
    );
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("keyboard only: units, a stepper, a view, turn and zoom, an export", async () => {
  const { page, log } = await openApp();
  try {
    const tabTo = async (name, max = 200) => {
      for (let i = 0; i < max; i++) {
        await page.keyboard.press("Tab");
        const f = await probe(page, "focused");
        if (f?.what.includes(name)) return f;
      }
      throw new Error(`Tab never reached ${name}`);
    };
    // Units: a radio group; the arrow key moves the choice.
    await tabTo('"cm · kg"');
    await page.keyboard.press("ArrowRight");
    await page.waitForFunction(() => window.__bodyfit.units() === "imperial");
    assert.equal(await page.locator('.row[data-name="stature"] .unit').textContent(), "in");
    // A view button and the turn and zoom buttons, with Enter and Space.
    await tabTo('"Front"');
    await page.keyboard.press("Enter");
    const front = await page.evaluate(() => window.__bodyfit.view());
    assert.ok(Math.abs(front.position.x - front.target.x) < 1, "the camera is in front");
    await tabTo('"Turn right"');
    await page.keyboard.press("Space");
    const turned = await page.evaluate(() => window.__bodyfit.view());
    assert.ok(Math.abs(turned.position.x - turned.target.x) > 100, "the camera turned");
    await tabTo('"Zoom in"');
    await page.keyboard.press("Enter");
    const zoomed = await page.evaluate(() => window.__bodyfit.view());
    assert.ok(zoomed.distance < turned.distance * 0.9, "the camera came closer");
    // A stepper: + adds 1 in to the value as shown, and the body is re-estimated.
    const before = await hookOf(page);
    const shown = Number(await page.getByRole("textbox", { name: "Stature" }).inputValue());
    await tabTo('"Increase Stature"');
    await page.keyboard.press("Enter");
    const after = await waitForFullBody(page, { after: before.estimates });
    assert.ok(
      Math.abs(after.result.requested.stature - (shown + 1) * 25.4) < 0.01,
      `stature ${after.result.requested.stature} mm after ${shown} in + 1 in`,
    );
    // An export, from the keyboard.
    await tabTo('"Measurements JSON"');
    const download = page.waitForEvent("download");
    await page.keyboard.press("Enter");
    assert.match((await download).suggestedFilename(), /^bodyfit-female\.json$/);
    await shootPage(page, "a11y-keyboard-flow");
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("steppers: − and + change the value shown by one unit, include a left-out row, stop at the range", async () => {
  const { page, log } = await openApp();
  try {
    const field = (name) => page.getByRole("textbox", { name });
    let hook = await hookOf(page);
    // Decrease twice: −2 cm from the value shown.
    const waist = Number(await field("Waist circumference").inputValue());
    const minus = page.getByRole("button", { name: "Decrease Waist circumference" });
    await minus.click();
    await minus.click();
    hook = await waitForFullBody(page, { after: hook.estimates + 1 });
    assert.equal(hook.result.requested.waist_circumference, Math.round((waist - 2) * 10));
    assert.equal(await field("Waist circumference").inputValue(), (waist - 2).toFixed(1));

    // A row left out starts from its prediction and is included.
    assert.ok(!("knee_height" in hook.result.requested));
    const predicted = Number(await field("Knee height").inputValue());
    await page.getByRole("button", { name: "Increase Knee height" }).click();
    hook = await waitForFullBody(page, { after: hook.estimates });
    assert.equal(hook.result.requested.knee_height, Math.round((predicted + 1) * 10));
    assert.ok(await page.getByRole("checkbox", { name: "Use Knee height" }).isChecked());

    // At the top of the range, + stays there and shows no error.
    const max = await page.locator("#slider-knee-height").getAttribute("max");
    await field("Knee height").fill(max);
    await field("Knee height").press("Enter");
    hook = await waitForFullBody(page, { after: hook.estimates });
    await page.getByRole("button", { name: "Increase Knee height" }).click();
    hook = await waitForFullBody(page, { after: hook.estimates });
    assert.equal(await field("Knee height").inputValue(), max);
    assert.ok(await page.locator("#error-knee-height").isHidden());
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("turn and zoom buttons: the single-pointer alternative to dragging and pinching", async () => {
  const { page, log } = await openApp();
  try {
    const view = () => page.evaluate(() => window.__bodyfit.view());
    const azimuth = (v) =>
      (Math.atan2(v.position.x - v.target.x, v.position.z - v.target.z) * 180) / Math.PI;
    await page.getByRole("button", { name: "Front" }).click();
    const start = await view();
    await page.getByRole("button", { name: "Turn right" }).click();
    const right = await view();
    // Turning right turns the body as dragging it to the right does: the camera goes clockwise
    // seen from above (azimuth down) by 22.5°, at the same distance and height.
    assert.ok(Math.abs(azimuth(right) - azimuth(start) + 22.5) < 0.01, `${azimuth(right)}°`);
    assert.ok(Math.abs(right.distance - start.distance) < 0.01);
    assert.ok(Math.abs(right.position.y - start.position.y) < 0.01);
    await page.getByRole("button", { name: "Turn left" }).click();
    await page.getByRole("button", { name: "Turn left" }).click();
    assert.ok(Math.abs(azimuth(await view()) - azimuth(start) - 22.5) < 0.01);
    await page.getByRole("button", { name: "Zoom in" }).click();
    assert.ok(Math.abs((await view()).distance * 1.25 - start.distance) < 0.01);
    for (let i = 0; i < 30; i++) await page.getByRole("button", { name: "Zoom out" }).click();
    const out = await view();
    assert.ok(out.distance <= start.distance * 5 + 0.01, "zoom stops at the controls' limit");
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("verdicts: a word and a symbol of its own shape beside the colour", async (t) => {
  const { page } = await openApp(kInconsistentLink);
  try {
    const rows = await page.$$eval(".row[data-fit]", (list) =>
      list.map((r) => ({
        name: r.dataset.name,
        fit: r.dataset.fit,
        word: r.querySelector(".verdict")?.textContent.replace(/^\S\s*/u, ""),
        symbol: r.querySelector(".verdict-symbol")?.textContent,
        text: r.querySelector(".fit").textContent,
      })),
    );
    t.diagnostic(rows.map((r) => `${r.name}: ${r.text}`).join("; "));
    assert.ok(rows.length >= 5, "the used rows have verdicts");
    for (const r of rows) assert.equal(r.word, r.fit, `${r.name}: the verdict is written out`);
    assert.ok(
      rows.some((r) => r.fit !== "within"),
      "this body has at least one verdict that is not within the allowance",
    );
    // One symbol per verdict, different for each.
    const symbols = new Map(rows.map((r) => [r.fit, r.symbol]));
    assert.equal(new Set(symbols.values()).size, symbols.size, "a different symbol per verdict");
    await page.locator(".row[data-fit]:not([data-fit='within'])").first().scrollIntoViewIfNeeded();
    await shootPage(page, "a11y-verdicts");
  } finally {
    await page.close();
  }
});

test("forced colours (high contrast): the chosen option of each switch still stands out", async () => {
  const { page, log } = await openApp();
  try {
    await page.emulateMedia({ forcedColors: "active" });
    // The colour seen: a transparent background shows its nearest painted ancestor's.
    const looks = await page.$$eval(".segmented", (groups) => {
      const seen = (el) => {
        for (let e = el; e; e = e.parentElement) {
          const c = getComputedStyle(e).backgroundColor;
          if (!/rgba\(.*, 0\)$/.test(c) && c !== "transparent") return c;
        }
        return "canvas";
      };
      return groups.map((g) =>
        [...g.querySelectorAll("label")].map((l) => ({
          checked: l.querySelector("input").checked,
          background: seen(l),
        })),
      );
    });
    for (const options of looks) {
      const chosen = options.find((o) => o.checked);
      for (const other of options.filter((o) => !o.checked)) {
        assert.notEqual(chosen.background, other.background, JSON.stringify(options));
      }
    }
    await shootPage(page, "a11y-forced-colors");
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});
