// Poses in the page (issue 17): the body is a SkinnedMesh, the pose picker switches it in one
// frame, the pose is in the URL and survives re-estimation and reloads, tape lines only in the
// rest pose; the rigged GLB and the VRM (through its export dialog) download and validate.
// Screenshots of every pose go to test-results/pose-*.png.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import validator from "gltf-validator";
import {
  startBrowser,
  openPage,
  waitForFullBody,
  assertCleanLog,
  shootViewport,
  kResultsDir,
} from "./helpers.mjs";

let browser;

before(async () => {
  browser = await startBrowser();
});

after(async () => {
  await browser?.close();
});

const poseOf = (page) => page.evaluate(() => window.__bodyfit.pose);

/** Picks a pose as a user would and reports the frames drawn until it is on screen. */
async function pickPose(page, id) {
  return page.evaluate(async (poseId) => {
    const select = document.getElementById("pose");
    const before = window.__bodyfit.rendering.framesDrawn;
    const t0 = performance.now();
    select.value = poseId;
    select.dispatchEvent(new Event("change"));
    const handlerMs = performance.now() - t0;
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
    return {
      handlerMs,
      frames: window.__bodyfit.rendering.framesDrawn - before,
      pose: window.__bodyfit.pose,
    };
  }, id);
}

async function downloadOf(page, click) {
  const [download] = await Promise.all([page.waitForEvent("download"), click()]);
  const file = path.join(kResultsDir, download.suggestedFilename());
  await download.saveAs(file);
  return { name: download.suggestedFilename(), bytes: fs.readFileSync(file) };
}

test("pose picker: skinned body, one frame per switch, URL state, tapes on rest only", async (t) => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    let hook = await waitForFullBody(page);
    let pose = await poseOf(page);
    assert.equal(pose.skinned, true, "the body is a SkinnedMesh");
    assert.equal(pose.name, "rest");
    assert.equal(pose.tapesShown, true);
    const hands = {};
    for (const id of ["rest", "tpose", "relaxed", "walk"]) {
      const r = await pickPose(page, id);
      t.diagnostic(`${id}: change handler ${r.handlerMs.toFixed(2)} ms, frames drawn ${r.frames}`);
      assert.equal(r.pose.name, id);
      assert.ok(r.frames >= 1, "drawn at the next frame");
      assert.equal(r.pose.tapesShown, id === "rest");
      hands[id] = r.pose.leftHand;
      await shootViewport(page, `pose-${id}`);
      assert.match(page.url(), id === "rest" ? /^(?!.*pose=)/ : new RegExp(`pose=${id}`));
    }
    // T-pose: the hand is out to the side at shoulder height, relaxed: low by the hip.
    assert.ok(hands.tpose[0] > hands.rest[0] + 150, "T-pose hand further out");
    assert.ok(hands.tpose[1] > hands.rest[1] + 200, "T-pose hand higher");
    assert.ok(hands.relaxed[1] < hands.rest[1], "relaxed hand lower");

    // Re-estimation keeps the pose (a new stature through the link).
    await page.evaluate(() => {
      location.hash = location.hash.replace(/stature:\d+/, "stature:1820");
    });
    hook = await waitForFullBody(page, { after: hook.estimates });
    pose = await poseOf(page);
    assert.equal(pose.name, "walk");
    assert.equal(pose.skinned, true);
    assert.ok(Math.abs(hook.result.requested.stature - 1820) < 2, "the new stature was estimated");

    // A reload from the URL opens in the pose.
    const url = page.url();
    const second = await openPage(browser.context, url);
    await waitForFullBody(second.page);
    assert.equal((await poseOf(second.page)).name, "walk");
    assert.equal(await second.page.locator("#pose").inputValue(), "walk");
    await second.page.close();
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("rigged GLB and VRM downloads: validator, VRM meta from the export dialog", async (t) => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    await waitForFullBody(page);
    const glb = await downloadOf(page, () =>
      page.getByRole("button", { name: "Rigged GLB", exact: true }).click(),
    );
    assert.equal(glb.name, "bodyfit-female-rigged.glb");
    const glbReport = await validator.validateBytes(new Uint8Array(glb.bytes));
    t.diagnostic(
      `rigged GLB: ${glbReport.issues.numErrors} errors, ${glbReport.issues.numWarnings} warnings`,
    );
    assert.equal(glbReport.issues.numErrors, 0);
    assert.equal(glbReport.issues.numWarnings, 0);

    await page.getByRole("button", { name: "VRM avatar", exact: true }).click();
    const dialog = page.locator("#vrm-dialog");
    await dialog.waitFor({ state: "visible" });
    await shootViewport(page, "vrm-dialog-behind");
    await page.screenshot({ path: path.join(kResultsDir, "vrm-dialog.png") });
    await dialog.getByLabel("Name", { exact: true }).fill("Test avatar");
    await dialog.getByLabel("Author", { exact: true }).fill("A. Tester");
    await dialog.getByLabel("Commercial use").selectOption("personalProfit");
    await dialog.getByLabel("Redistribution", { exact: true }).check();
    const vrm = await downloadOf(page, () =>
      dialog.getByRole("button", { name: "Export .vrm" }).click(),
    );
    assert.equal(vrm.name, "bodyfit-female.vrm");
    const vrmReport = await validator.validateBytes(new Uint8Array(vrm.bytes));
    assert.equal(vrmReport.issues.numErrors, 0);
    // The JSON chunk: VRMC_vrm with the dialog's answers.
    const jsonLength = vrm.bytes.readUInt32LE(12);
    const gltf = JSON.parse(vrm.bytes.subarray(20, 20 + jsonLength).toString("utf8"));
    const meta = gltf.extensions.VRMC_vrm.meta;
    assert.equal(gltf.extensions.VRMC_vrm.specVersion, "1.0");
    assert.equal(meta.name, "Test avatar");
    assert.deepEqual(meta.authors, ["A. Tester"]);
    assert.equal(meta.commercialUsage, "personalProfit");
    assert.equal(meta.allowRedistribution, true);
    assert.equal(meta.allowExcessivelyViolentUsage, false);
    assert.match(meta.thirdPartyLicenses, /MakeHuman.*CC0/);
    assert.equal(await dialog.isVisible(), false, "the dialog closed");
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});
