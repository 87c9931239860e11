// The size advisor in the example shop (dist/examples/shop.html), as a shopper meets it: the
// facade, the questions, the recommendation and "See my body", at 1280 × 800 and with the keyboard
// alone at 390 × 844; units round trips including ft + in and st + lb; a bad chart URL and bad
// answers; the events' details; no request of a whole session carries a measurement; remember me /
// forget me; axe-core on the shop page and the open dialog. Screenshots go to test-results/.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import AxeBuilder from "@axe-core/playwright";
import { startBrowser, screenshotPath } from "./helpers.mjs";

const kShop = "examples/shop.html";
const kPhone = { width: 390, height: 844 };
let browser;

before(async () => {
  browser = await startBrowser();
});
after(async () => {
  await browser?.close();
});

/** Opens the shop, recording every request (URL and body) the page and its workers make. */
async function openShop({ viewport, beforeGoto } = {}) {
  const page = await browser.context.newPage();
  if (viewport) await page.setViewportSize(viewport);
  const requests = [];
  const errors = [];
  page.on("request", (r) => requests.push({ url: r.url(), body: r.postData() ?? "" }));
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("console", (m) => m.type() === "error" && errors.push(m.text()));
  await beforeGoto?.(page);
  await page.goto(new URL(kShop, browser.server.url).href);
  await page.waitForFunction(() => customElements.get("bodyfit-size-advisor"));
  return { page, requests, errors };
}

const events = (page, type) =>
  page.evaluate((t) => window.__advisorEvents.filter((e) => !t || e.type === t), type);

// The <dialog>'s "close" event is queued as a task after close(), so the element's own close event
// arrives after the click or key that caused it has returned: wait for it rather than read at once.
async function closeEvent(page) {
  await page.waitForFunction(() => window.__advisorEvents.some((e) => e.type === "close"));
  return (await events(page, "close")).at(-1);
}

function advisor(page, id) {
  const root = page.locator(`#${id}`);
  return {
    root,
    facade: root.locator('button[part="button"]'),
    dialog: root.locator("dialog"),
    field: (name) => root.locator(`input[name="${name}"]`),
    submit: root.locator('dialog button[type="submit"]'),
    alert: root.locator("dialog [role=alert]"),
  };
}

async function answerQuestions(page, a, values) {
  // At most three questions; each answered from `values` (measurement → number in the shown unit).
  const asked = [];
  for (let i = 0; i < 4; i++) {
    await page.waitForFunction(
      (id) => {
        const d = document.getElementById(id).shadowRoot.querySelector("dialog");
        return d.querySelector('form[data-form="question"]') || d.querySelector('[part="result"]');
      },
      a.root.elementHandle ? await a.root.getAttribute("id") : null,
    );
    if ((await a.root.locator('[part="result"]').count()) > 0) return asked;
    const label = await a.root.locator('label[for="answer"]').textContent();
    asked.push(label);
    const name = Object.keys(values).find((n) => label.toLowerCase().startsWith(n));
    assert.ok(name, `no test value for the question "${label}"`);
    await a.field("answer").fill(String(values[name]));
    await a.submit.click();
  }
  assert.fail("more than three questions");
}

test("facade → questions → recommendation → see my body, desktop, events, privacy", async () => {
  const { page, requests, errors } = await openShop();
  const a = advisor(page, "advisor-top");
  await page.screenshot({ path: screenshotPath("advisor-desktop-1-facade") });
  // Before any interaction only the facade is loaded: no panel, no wasm, no sizing file.
  assert.ok(
    !requests.some((r) => /panel|\.wasm|female|charts\//.test(r.url)),
    "engine loaded early",
  );
  await a.facade.click();
  await a.field("h-cm").waitFor();
  const ready = await events(page, "ready");
  assert.equal(ready.length, 1);
  assert.equal(ready[0].detail.sex, "female");
  assert.deepEqual(ready[0].detail.inStock, ["82", "86", "90", "94", "98", "102", "106"]);
  assert.equal(ready[0].detail.sizes.length, 10);
  await page.screenshot({ path: screenshotPath("advisor-desktop-2-basics") });
  await a.field("h-cm").fill("167.5");
  await a.field("w-kg").fill("63.5");
  await a.submit.click();
  await a.root.locator('form[data-form="question"]').waitFor();
  assert.equal(
    await a.root.locator(".how svg path").count(),
    3,
    "the picture: body + two tape halves",
  );
  await page.screenshot({ path: screenshotPath("advisor-desktop-3-question") });
  const asked = await answerQuestions(page, a, { chest: 91.5, waist: 77.5, hips: 99.5 });
  assert.ok(asked.length >= 1 && asked.length <= 3, `questions: ${asked}`);
  const result = a.root.locator('[part="result"]');
  await result.waitFor();
  const size = await result.locator(".big").getAttribute("data-size");
  assert.match(await result.locator(".sure").textContent(), /(Very likely|Likely|Unsure) \(\d+%\)/);
  const zones = await a.root.locator('[part="zones"] tr').allTextContents();
  assert.equal(zones.length, 3, "one row per chart zone");
  for (const row of zones) assert.match(row, / cm/, `zone in the shopper's units: ${row}`);
  assert.match(zones.join(" "), /Good fit|Slightly tight|Slightly loose|Tight|Loose/);
  assert.match(await result.locator("ul").first().textContent(), /Worked out from Height, Weight/);
  await page.screenshot({ path: screenshotPath("advisor-desktop-4-result"), fullPage: true });
  await result.screenshot({ path: screenshotPath("advisor-desktop-4-result-panel") });

  const [rec] = await events(page, "recommend");
  assert.equal(rec.detail.size, size);
  assert.ok(rec.detail.probability > 0 && rec.detail.probability <= 1);
  assert.ok(["high", "medium", "low"].includes(rec.detail.confidence));
  assert.equal(rec.detail.zones.length, 3);
  assert.equal(rec.detail.questionsAsked, asked.length);
  assert.ok(!("predicted" in rec.detail.zones[0]), "events carry verdicts, never body values");

  // Another size: select, then add to cart.
  const other = await a.root
    .locator('button[data-action="size"]:not([disabled])')
    .evaluateAll(
      (buttons, best) => buttons.map((b) => b.dataset.size).find((s) => s !== best),
      size,
    );
  await a.root.locator(`#size-${other}`).click();
  const select = (await events(page, "select")).at(-1);
  assert.deepEqual([select.detail.size, select.detail.recommended], [other, false]);
  assert.equal(await a.root.locator(`#size-${other}`).getAttribute("aria-pressed"), "true");
  await a.root.locator('button[data-action="cart"]').click();
  const cart = (await events(page, "add-to-cart")).at(-1);
  assert.equal(cart.detail.size, other);
  assert.equal(await page.locator('[data-cart="advisor-top"]').textContent(), `size ${other}`);

  // See my body: the full module, the mesh model and three.js, only now.
  assert.ok(!requests.some((r) => /bfmodel|bodyfit_core/.test(r.url)), "mesh loaded before asked");
  await a.root.locator('button[data-action="body"]').click();
  await a.root.locator(".view canvas").waitFor({ timeout: 90_000 });
  await a.root.locator(".legend:not([hidden])").waitFor();
  assert.ok(
    requests.some((r) => /female\.bfmodel/.test(r.url)),
    "the mesh model was fetched",
  );
  await a.root.locator('button[data-view="side"]').click();
  await a.root
    .locator('[part="body-view"]')
    .screenshot({ path: screenshotPath("advisor-desktop-5-body") });

  await a.root.locator('button[data-action="close"]').click();
  const close = await closeEvent(page);
  assert.deepEqual(close.detail, { size: other, reason: "button" });
  assert.match(await a.facade.textContent(), new RegExp(`Your size: ${other}`));

  // Privacy: no request of the whole session carries a value the shopper typed (or its mm).
  const typed = ["167.5", "1675", "63.5", "91.5", "915", "77.5", "775", "99.5", "995"];
  for (const r of requests)
    for (const v of typed) {
      const re = new RegExp(`(?<![A-Za-z0-9_-])${v.replace(".", "\\.")}(?![0-9])`);
      assert.ok(!re.test(decodeURIComponent(r.url)) && !re.test(r.body), `${v} in ${r.url}`);
    }
  assert.ok(
    requests.every((r) => r.body === ""),
    "no request has a body",
  );
  assert.equal(
    await page.evaluate(() => localStorage.length),
    0,
    "nothing stored without remember me",
  );
  assert.deepEqual(errors, []);
  await page.close();
});

/** Presses Tab until the focused element (through shadow roots) matches; fails after 40. */
async function tabTo(page, selector) {
  for (let i = 0; i < 40; i++) {
    await page.keyboard.press("Tab");
    const hit = await page.evaluate((sel) => {
      let el = document.activeElement;
      while (el?.shadowRoot?.activeElement) el = el.shadowRoot.activeElement;
      return el?.matches(sel) ?? false;
    }, selector);
    if (hit) return;
  }
  assert.fail(`Tab never reached ${selector}`);
}

test("phone 390 × 844, keyboard only, German, ft + in and st + lb round trips", async () => {
  const { page, errors } = await openShop({ viewport: kPhone });
  const a = advisor(page, "advisor-trousers");
  await page.locator("#advisor-trousers").evaluate((el) => el.setAttribute("locale", "de"));
  assert.equal(await a.facade.textContent(), "Meine Größe finden");
  await page.screenshot({ path: screenshotPath("advisor-phone-1-facade") });
  await tabTo(page, '#advisor-trousers button[part="button"], button[part="button"]');
  // The first facade reached is the top's; go on to the trousers'.
  const onTrousers = await page.evaluate(() => document.activeElement?.id === "advisor-trousers");
  if (!onTrousers) await tabTo(page, 'button[part="button"]');
  await page.keyboard.press("Enter");
  await a.field("h-ft").waitFor();
  // units="us": ft + in and lb. Type with the keyboard, then switch units both ways.
  await tabTo(page, 'input[name="h-ft"]');
  await page.keyboard.type("5");
  await page.keyboard.press("Tab");
  await page.keyboard.type("9");
  await tabTo(page, 'input[name="w-lb"]');
  await page.keyboard.type("165");
  await page.screenshot({ path: screenshotPath("advisor-phone-2-basics") });
  await a.root.locator('select[name="height-unit"]').selectOption("cm");
  assert.equal(await a.field("h-cm").inputValue(), "175");
  await a.root.locator('select[name="height-unit"]').selectOption("ftin");
  assert.deepEqual(
    [await a.field("h-ft").inputValue(), await a.field("h-in").inputValue()],
    ["5", "9"],
  );
  await a.root.locator('select[name="weight-unit"]').selectOption("stlb");
  assert.deepEqual(
    [await a.field("w-st").inputValue(), await a.field("w-stlb").inputValue()],
    ["11", "11"],
  );
  await a.root.locator('select[name="weight-unit"]').selectOption("kg");
  assert.equal(await a.field("w-kg").inputValue(), "75");
  await a.root.locator('select[name="weight-unit"]').selectOption("lb");
  assert.equal(await a.field("w-lb").inputValue(), "165");
  // Submit with the keyboard, skip every question with the keyboard.
  await tabTo(page, 'button[type="submit"]');
  await page.keyboard.press("Enter");
  for (let i = 0; i < 3; i++) {
    await page.waitForFunction(() => {
      const d = document.getElementById("advisor-trousers").shadowRoot.querySelector("dialog");
      return d.querySelector('form[data-form="question"]') || d.querySelector('[part="result"]');
    });
    if ((await a.root.locator('[part="result"]').count()) > 0) break;
    if (i === 0) await page.screenshot({ path: screenshotPath("advisor-phone-3-question") });
    await tabTo(page, 'button[data-action="skip"]');
    await page.keyboard.press("Enter");
  }
  const result = a.root.locator('[part="result"]');
  await result.waitFor();
  assert.match(
    await result.locator(".sure").textContent(),
    /(Sehr wahrscheinlich|Wahrscheinlich|Unsicher) \(\d+\s?%\)/,
  );
  const zones = await a.root.locator('[part="zones"] tr').allTextContents();
  for (const row of zones) assert.match(row, / in/, `zones in inches: ${row}`);
  await page.screenshot({ path: screenshotPath("advisor-phone-4-result") });
  // The dialog scrolls inside itself on a phone: its end, with the size buttons and actions.
  await a.dialog.evaluate((d) => d.scrollTo(0, d.scrollHeight));
  await page.screenshot({ path: screenshotPath("advisor-phone-5-result-end") });
  // Every target in the dialog is at least 24 × 24 px.
  const small = await a.dialog.evaluate((d) =>
    [...d.querySelectorAll("button, input, select")]
      .filter((el) => el.offsetParent !== null)
      .map((el) => [el.getAttribute("name") ?? el.textContent.trim(), el.getBoundingClientRect()])
      .filter(([, r]) => r.width < 24 || r.height < 24)
      .map(([n]) => n),
  );
  assert.deepEqual(small, [], "targets under 24 px");
  await page.keyboard.press("Escape");
  const close = await closeEvent(page);
  assert.equal(close.detail.reason, "dismiss");
  assert.deepEqual(errors, []);
  await page.close();
});

test("a bad chart URL and bad answers give clear messages and error events", async () => {
  const { page } = await openShop();
  const a = advisor(page, "advisor-top");
  await page
    .locator("#advisor-top")
    .evaluate((el) => el.setAttribute("chart", "charts/missing.json"));
  await a.facade.click();
  await a.alert.waitFor();
  assert.match(
    await a.alert.textContent(),
    /size chart could not be loaded \(charts\/missing\.json\)/,
  );
  const [err] = await events(page, "error");
  assert.equal(err.detail.code, "ChartLoad");
  assert.match(err.detail.message, /404/);
  await page.screenshot({ path: screenshotPath("advisor-bad-chart") });
  // Live attribute: a good chart URL again, and the advisor recovers.
  await page
    .locator("#advisor-top")
    .evaluate((el) => el.setAttribute("chart", "charts/womens-tops.json"));
  await a.field("h-cm").waitFor();
  await a.field("h-cm").fill("abc");
  await a.field("w-kg").fill("60");
  await a.submit.click();
  assert.equal(await a.alert.textContent(), "Height: please enter a number.");
  assert.equal(await a.field("h-cm").getAttribute("aria-invalid"), "true");
  await a.field("h-cm").fill("400");
  await a.submit.click();
  assert.match(await a.alert.textContent(), /^Height must be between 99 cm and 269 cm\.$/);
  await page.screenshot({ path: screenshotPath("advisor-bad-answer") });
  const invalid = (await events(page, "error")).filter((e) => e.detail.code === "InvalidInput");
  assert.deepEqual(
    invalid.map((e) => e.detail.field),
    ["h-cm", "h-cm"],
  );
  // A bad tape answer.
  await a.field("h-cm").fill("165");
  await a.submit.click();
  await a.field("answer").waitFor();
  await a.field("answer").fill("5");
  await a.submit.click();
  assert.match(await a.alert.textContent(), /must be between/);
  // Live attributes on an open result: in-stock without the best size recommends again.
  await a.root.locator('button[data-action="skip"]').click();
  const best = await a.root.locator('[part="result"] .big').getAttribute("data-size");
  await page
    .locator("#advisor-top")
    .evaluate(
      (el, b) =>
        el.setAttribute(
          "in-stock",
          ["82", "86", "90", "94", "98"].filter((s) => s !== b).join(","),
        ),
      best,
    );
  await page.waitForFunction(
    (b) =>
      document.getElementById("advisor-top").shadowRoot.querySelector(".big")?.dataset.size !== b,
    best,
  );
  assert.equal(await a.root.locator(`#size-${best}`).isDisabled(), true);
  assert.match(await a.root.locator(`#size-${best}`).textContent(), /out of stock/);
  const again = (await events(page, "recommend")).at(-1);
  assert.notEqual(again.detail.size, best);
  // The locale attribute re-renders in German, numbers with a decimal comma.
  await page.locator("#advisor-top").evaluate((el) => el.setAttribute("locale", "de"));
  assert.match(await a.root.locator(".sure").textContent(), /\(\d+\s?%\)/);
  assert.equal(await a.root.locator("#advisor-title").textContent(), "Ihre Größe finden");
  await page.close();
});

test("remember me stores on this device only when asked; forget me deletes it", async () => {
  const { page } = await openShop();
  const a = advisor(page, "advisor-top");
  await a.facade.click();
  await a.field("h-cm").fill("170");
  await a.field("w-kg").fill("70");
  assert.equal(await page.evaluate(() => localStorage.length), 0);
  await a.root.locator('input[name="remember"]').check();
  assert.match(
    await page.evaluate(() => localStorage.getItem("bodyfit-size-advisor")),
    /"h-cm":"170"/,
  );
  await page.reload();
  await page.locator("#advisor-top").locator('button[part="button"]').click();
  await a.field("h-cm").waitFor();
  assert.equal(await a.field("h-cm").inputValue(), "170", "remembered after a reload");
  await a.root.locator('button[data-action="forget"]').click();
  assert.equal(await page.evaluate(() => localStorage.length), 0);
  assert.equal(await a.field("h-cm").inputValue(), "");
  assert.match(await a.root.locator(".note[role=status]").textContent(), /deleted/);
  await page.close();
});

test("axe-core: no serious or critical violation on the shop page and the open advisor", async () => {
  for (const viewport of [null, kPhone]) {
    const { page } = await openShop({ viewport });
    const check = async (what) => {
      const { violations } = await new AxeBuilder({ page }).analyze();
      const bad = violations.filter((v) => v.impact === "serious" || v.impact === "critical");
      assert.deepEqual(
        bad.map((v) => `${v.id}: ${v.nodes.map((n) => n.target.join(" ")).join(", ")}`),
        [],
        `${what} (${viewport ? "phone" : "desktop"})`,
      );
    };
    await check("shop page");
    const a = advisor(page, "advisor-top");
    await a.facade.click();
    await a.field("h-cm").waitFor();
    await check("basics");
    await a.field("h-cm").fill("165");
    await a.field("w-kg").fill("60");
    await a.submit.click();
    await a.field("answer").waitFor();
    await check("question");
    await a.root.locator('button[data-action="skip"]').click();
    await a.root.locator('[part="result"]').waitFor();
    await check("result");
    await page.close();
  }
});
