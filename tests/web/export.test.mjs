// Export and import: the GLB download parsed with three's GLTFLoader in node (the model's vertex
// count, metres, feet on the floor), OBJ and STL downloads, the measurements JSON downloaded and
// imported again through the file picker and by drag-and-drop.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import {
  startBrowser,
  openPage,
  waitForFullBody,
  assertCleanLog,
  shootPage,
  kResultsDir,
} from "./helpers.mjs";

let browser;

before(async () => {
  browser = await startBrowser();
});

after(async () => {
  await browser?.close();
});

/** Clicks an export button and returns the download's file name and bytes. */
async function downloadOf(page, buttonName) {
  const [download] = await Promise.all([
    page.waitForEvent("download"),
    page.getByRole("button", { name: buttonName, exact: true }).click(),
  ]);
  const file = path.join(kResultsDir, download.suggestedFilename());
  await download.saveAs(file);
  return { name: download.suggestedFilename(), bytes: fs.readFileSync(file), file };
}

function parseGlb(bytes) {
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  return new Promise((resolve, reject) => new GLTFLoader().parse(buffer, "", resolve, reject));
}

test("export GLB: three's GLTFLoader reads the model's vertex count, in metres", async (t) => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    const hook = await waitForFullBody(page);
    const modelVertices = await page.evaluate(() => window.__bodyfit.modelVertexCount);
    const { name, bytes } = await downloadOf(page, "GLB");
    assert.equal(name, "bodyfit-female.glb");
    assert.equal(bytes.subarray(0, 4).toString("latin1"), "glTF", "GLB magic");
    const gltf = await parseGlb(bytes);
    const meshes = [];
    gltf.scene.traverse((o) => o.isMesh && meshes.push(o));
    assert.equal(meshes.length, 1);
    const geometry = meshes[0].geometry;
    t.diagnostic(`GLB ${bytes.length} bytes, ${geometry.attributes.position.count} vertices`);
    assert.equal(geometry.attributes.position.count, modelVertices);
    assert.equal(geometry.index.count / 3, hook.triangleCount);
    assert.ok(geometry.attributes.normal, "normals exported");
    // Metres, standing on the floor: the height is the requested stature within its allowance.
    gltf.scene.updateMatrixWorld(true);
    geometry.applyMatrix4(meshes[0].matrixWorld);
    geometry.computeBoundingBox();
    const { min, max } = geometry.boundingBox;
    const stature = hook.result.requested.stature / 1000;
    assert.ok(Math.abs(min.y) < 0.002, `feet at y = ${min.y} m`);
    assert.ok(Math.abs(max.y - min.y - stature) < 0.01, `height ${max.y - min.y} m`);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("export OBJ and STL: one vertex per model vertex, one facet per triangle", async () => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    const hook = await waitForFullBody(page);
    const obj = (await downloadOf(page, "OBJ")).bytes.toString("utf8");
    assert.equal(obj.match(/^v /gm).length, hook.vertexCount);
    assert.equal(obj.match(/^f /gm).length, hook.triangleCount);
    const stl = (await downloadOf(page, "STL")).bytes;
    // Binary STL: 80-byte header, uint32 count, 50 bytes per facet.
    assert.equal(stl.readUInt32LE(80), hook.triangleCount);
    assert.equal(stl.length, 84 + 50 * hook.triangleCount);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});

test("measurements JSON: export, then import by file picker and by drag-and-drop", async () => {
  const { page, log } = await openPage(browser.context, browser.server.url);
  try {
    let hook = await waitForFullBody(page);
    const { bytes, file } = await downloadOf(page, "Measurements JSON");
    const doc = JSON.parse(bytes.toString("utf8"));
    assert.equal(doc.format, "bodyfit measurements");
    assert.equal(doc.sex, "female");
    assert.deepEqual(doc.measurements, hook.result.requested);
    assert.ok(Object.keys(doc.predicted).length > 0);

    // Import a file with other values through the file picker.
    const edited = { ...doc, measurements: { stature: 1720, waist_circumference: 800 } };
    const editedFile = path.join(kResultsDir, "bodyfit-import.json");
    fs.writeFileSync(editedFile, JSON.stringify(edited));
    await page.setInputFiles("#import-file", editedFile);
    hook = await waitForFullBody(page, { after: hook.estimates });
    assert.deepEqual(hook.result.requested, { stature: 1720, waist_circumference: 800 });
    assert.equal(
      await page.getByRole("textbox", { name: "Stature" }).inputValue(),
      "172.0",
      "the editor shows the imported value",
    );

    // Drop the first file back onto the page.
    const dataTransfer = await page.evaluateHandle(
      (text) => {
        const dt = new DataTransfer();
        dt.items.add(new File([text], "dropped.json", { type: "application/json" }));
        return dt;
      },
      fs.readFileSync(file, "utf8"),
    );
    await page.dispatchEvent("#viewport", "dragenter", { dataTransfer });
    assert.ok(await page.isVisible("#drop-overlay"), "drop overlay shown");
    await shootPage(page, "export-drop-overlay");
    await page.dispatchEvent("#viewport", "drop", { dataTransfer });
    hook = await waitForFullBody(page, { after: hook.estimates });
    assert.deepEqual(hook.result.requested, doc.measurements);
    assert.ok(await page.isHidden("#drop-overlay"));

    // A file that is not measurements is refused with a message; the body stays.
    const junk = path.join(kResultsDir, "bodyfit-junk.json");
    fs.writeFileSync(junk, "[1, 2, 3]");
    await page.setInputFiles("#import-file", junk);
    await page.waitForSelector("#notice:not([hidden])");
    assert.match(await page.textContent("#notice-text"), /Could not import bodyfit-junk\.json/);
    assert.deepEqual((await waitForFullBody(page)).result.requested, doc.measurements);
    assertCleanLog(log);
  } finally {
    await page.close();
  }
});
