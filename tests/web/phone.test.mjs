// The app on phones (390 × 844 and 360 × 740, touch, mobile viewport; the layout also at 320 px,
// the reflow width of WCAG 1.4.10) and on a 1280 × 800 desktop, measured on the real layout: no
// label wraps, no target under 24 × 24 px, nothing scrolls inside the scrolling page, the status
// line stays clear of the body's projected box in every view, the sticky view never hides the
// focused control, one-finger touch orbits, a pinch zooms and a tap on a stepper re-estimates.
// Screenshots go to test-results/.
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
import {
  kPhones,
  kDesktop,
  kReflow,
  probe,
  intersects,
  assertTargets,
  tabWalk,
} from "./layout.mjs";

let phone;
let desktop;

before(async () => {
  phone = await startBrowser({
    contextOptions: { viewport: kPhones[0], hasTouch: true, isMobile: true },
  });
  desktop = await startBrowser();
});

after(async () => {
  await phone?.close();
  await desktop?.close();
});

async function openApp(browser, viewport) {
  const opened = await openPage(browser.context, browser.server.url, {
    beforeGoto: (page) => page.setViewportSize(viewport),
  });
  await waitForFullBody(opened.page);
  return opened;
}

const sizeName = ({ width, height }) => `${width}x${height}`;

/** Waits until the camera stops moving (OrbitControls damping settles after a gesture). */
async function settledView(page) {
  let last = await page.evaluate(() => window.__bodyfit.view());
  for (let i = 0; i < 60; i++) {
    await page.waitForTimeout(100);
    const now = await page.evaluate(() => window.__bodyfit.view());
    const moved = Math.hypot(
      now.position.x - last.position.x,
      now.position.y - last.position.y,
      now.position.z - last.position.z,
    );
    if (moved < 0.5) return now;
    last = now;
  }
  return last;
}

/** The status line's box never meets the body's projected box, in the first and named views. */
async function assertStatusClearOfBody(t, page, viewport) {
  for (const view of ["default", "front", "side", "back"]) {
    if (view !== "default") await page.click(`[data-view="${view}"]`);
    const { bodyBox, canvas } = await settledView(page);
    const status = await probe(page, "box", "#status");
    const fmt = (b) =>
      `${b.left.toFixed(0)},${b.top.toFixed(0)}–${b.right.toFixed(0)},${b.bottom.toFixed(0)}`;
    t.diagnostic(
      `${sizeName(viewport)} ${view}: body ${fmt(bodyBox)}, status ${fmt(status)}, canvas ${fmt(canvas)}`,
    );
    assert.ok(!intersects(status, bodyBox), `${view} view: the status line covers the body`);
    // The body's box is inside the canvas: nothing of it is cut off.
    assert.ok(bodyBox.top >= canvas.top && bodyBox.bottom <= canvas.bottom, `${view}: in frame`);
  }
}

for (const viewport of [...kPhones, kReflow]) {
  const name = sizeName(viewport);

  test(`phone ${name}: one scrolling page, nothing wraps, every target ≥ 24 px, status clear of the body`, async (t) => {
    const { page, log } = await openApp(phone, viewport);
    try {
      await shootPage(page, `phone-${name}`);
      const scroll = await probe(page, "scrollers");
      assert.deepEqual(scroll.elements, [], "elements scrolling inside the page");
      assert.ok(scroll.documentY, "the page itself scrolls (the editor is below the view)");
      assert.equal(scroll.documentX, false, "no sideways scrolling");
      assert.deepEqual(await probe(page, "wrapped"), [], "labels on more than one line");
      assertTargets(await probe(page, "targets"), viewport.width);

      // The toolbar takes two rows at most; the unit switch is one line per option.
      const toolbar = await probe(page, "box", ".toolbar");
      t.diagnostic(`toolbar ${toolbar.height.toFixed(0)} px high`);
      assert.ok(toolbar.height <= 2 * 32 + 24, `toolbar ${toolbar.height} px`);
      await assertStatusClearOfBody(t, page, viewport);

      // Scrolled to the exports, the view stays at the top and the exports are below it.
      await page.locator('[data-export="glb"]').scrollIntoViewIfNeeded();
      const stage = await probe(page, "box", ".stage");
      const exports = await probe(page, "box", ".share");
      assert.ok(Math.abs(stage.top) < 1, `the view sticks to the top (top ${stage.top})`);
      assert.ok(exports.top >= stage.bottom - 1, "the exports are not under the view");
      await shootPage(page, `phone-${name}-exports`);
      assertCleanLog(log);
    } finally {
      await page.close();
    }
  });

  if (viewport === kReflow) continue; // the layout is the same as at 360 px, a little tighter

  test(`phone ${name}: Tab reaches every control and the sticky view never hides it`, async (t) => {
    const { page, log } = await openApp(phone, viewport);
    try {
      const { stops, visited } = await tabWalk(page);
      t.diagnostic(`${stops.length} tab stops, ${visited.length} visited`);
      assert.deepEqual(
        visited.map((v) => v.index),
        stops.map((s) => s.index),
        "every stop once, in order",
      );
      const hidden = visited.filter((v) => !v.visible).map((v) => v.what);
      assert.deepEqual(hidden, [], "focused controls covered by something else");
      assertCleanLog(log);
    } finally {
      await page.close();
    }
  });
}

test("phone: one-finger touch orbits, a pinch zooms, the page does not scroll meanwhile; a swipe on the editor does", async (t) => {
  const { page, log } = await openApp(phone, kPhones[0]);
  try {
    const cdp = await page.context().newCDPSession(page);
    const canvas = await probe(page, "box", "#viewport canvas");
    const [cx, cy] = [(canvas.left + canvas.right) / 2, (canvas.top + canvas.bottom) / 2];
    const touch = (type, points) =>
      cdp.send("Input.dispatchTouchEvent", {
        type,
        touchPoints: points.map(([x, y], id) => ({ x, y, id, radiusX: 4, radiusY: 4, force: 1 })),
      });
    const azimuth = (v) =>
      (Math.atan2(v.position.x - v.target.x, v.position.z - v.target.z) * 180) / Math.PI;
    const start = await settledView(page);

    // One finger, 120 px to the right.
    await touch("touchStart", [[cx - 60, cy]]);
    for (let i = 1; i <= 12; i++) {
      await touch("touchMove", [[cx - 60 + 10 * i, cy]]);
      await page.waitForTimeout(16);
    }
    await touch("touchEnd", []);
    const orbited = await settledView(page);
    const turned = azimuth(orbited) - azimuth(start);
    t.diagnostic(
      `one-finger drag 120 px: azimuth ${azimuth(start).toFixed(1)}° → ${azimuth(orbited).toFixed(1)}°, ` +
        `distance ${start.distance.toFixed(0)} → ${orbited.distance.toFixed(0)} mm`,
    );
    assert.ok(Math.abs(turned) > 10, `turned ${turned.toFixed(1)}°`);
    assert.ok(
      Math.abs(orbited.distance / start.distance - 1) < 0.02,
      "orbiting keeps the distance",
    );

    // Two fingers moving apart: zoom in.
    await touch("touchStart", [
      [cx - 30, cy],
      [cx + 30, cy],
    ]);
    for (let i = 1; i <= 10; i++) {
      await touch("touchMove", [
        [cx - 30 - 8 * i, cy],
        [cx + 30 + 8 * i, cy],
      ]);
      await page.waitForTimeout(16);
    }
    await touch("touchEnd", []);
    const pinched = await settledView(page);
    t.diagnostic(
      `pinch 60 → 220 px: distance ${orbited.distance.toFixed(0)} → ${pinched.distance.toFixed(0)} mm`,
    );
    assert.ok(pinched.distance < 0.8 * orbited.distance, "pinching out brings the camera closer");
    assert.equal(await page.evaluate(() => window.scrollY), 0, "the page did not scroll");
    await shootPage(page, "phone-390x844-after-touch");

    // A swipe up on the editor, below the view, scrolls the page: the view takes only its own
    // touches.
    const stage = await probe(page, "box", ".stage");
    const y0 = Math.min(kPhones[0].height - 20, stage.bottom + 240);
    await touch("touchStart", [[200, y0]]);
    for (let i = 1; i <= 10; i++) {
      await touch("touchMove", [[200, y0 - 20 * i]]);
      await page.waitForTimeout(16);
    }
    await touch("touchEnd", []);
    await page.waitForFunction(() => window.scrollY > 100, null, { timeout: 5000 });
    const after = await page.evaluate(() => window.__bodyfit.view());
    assert.ok(Math.abs(after.distance - pinched.distance) < 1, "the swipe left the camera alone");
    await cdp.detach();
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("phone: a tap on a stepper changes the value by 1 cm and re-estimates", async () => {
  const { page, log } = await openApp(phone, kPhones[1]);
  try {
    const before = await hookOf(page);
    // The step starts from the value as shown (to 0.1 cm).
    const shown = await page.getByRole("textbox", { name: "Stature" }).inputValue();
    await page.getByRole("button", { name: "Increase Stature" }).tap();
    const after = await waitForFullBody(page, { after: before.estimates });
    assert.equal(after.result.requested.stature, Math.round(Number(shown) * 10) + 10);
    assert.equal(
      await page.getByRole("textbox", { name: "Stature" }).inputValue(),
      (Number(shown) + 1).toFixed(1),
    );
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test(`desktop ${sizeName(kDesktop)}: one scroll container, nothing wraps, targets ≥ 24 px, status clear of the body`, async (t) => {
  const { page, log } = await openApp(desktop, kDesktop);
  try {
    await shootPage(page, "desktop-1280x800");
    const scroll = await probe(page, "scrollers");
    // The side panel scrolls on its own beside the fixed view; the page itself does not scroll.
    assert.deepEqual(
      scroll.elements.map((e) => e.what),
      ['aside "Measurements"'],
      "only the side panel scrolls",
    );
    assert.equal(scroll.documentY || scroll.documentX, false, "the page itself does not scroll");
    assert.deepEqual(await probe(page, "wrapped"), [], "labels on more than one line");
    assertTargets(await probe(page, "targets"), kDesktop.width);
    await assertStatusClearOfBody(t, page, kDesktop);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});
