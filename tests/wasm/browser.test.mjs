// The package in a browser as the web app gets it: a tiny page importing 'bodyfit' by its public
// entry, bundled by Vite (the worker via the package's own new URL("./worker.js",
// import.meta.url)), served from 127.0.0.1 and run in headless Chromium: main-thread and worker
// estimates, typed errors, the same body from both.
import { test } from "node:test";
import assert from "node:assert/strict";
import { copyFileSync, mkdirSync, mkdtempSync, rmSync, symlinkSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

import { build } from "vite";
import { chromium } from "playwright-core";

import { startServer } from "../../tools/serve.mjs";
import { modelPath, root } from "./helpers.mjs";

const page = `<!doctype html>
<html><head><meta charset="utf-8"><link rel="icon" href="data:,"></head>
<body><pre id="out">running</pre><script type="module" src="./main.js"></script></body></html>`;

const main = `
import { createBodyfit, createBodyfitWorker, BodyfitError, SupersededError } from "bodyfit";
const out = document.getElementById("out");
try {
  const input = { stature: 1700, waist_circumference: 820 };
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel("./female.bfmodel");
  const r = model.estimate(input, { stages: "full" });
  let code = null;
  try { model.estimate({ stature: -1 }); } catch (e) { code = e instanceof BodyfitError && e.code; }
  let typeError = false;
  try { model.estimate({ stature: "1700" }); } catch (e) { typeError = e instanceof TypeError; }
  const worker = await createBodyfitWorker();
  const remote = await worker.loadModel("./female.bfmodel");
  const first = remote.estimate({ stature: 1600 });
  const stale = remote.estimate({ stature: 1650 }).catch((e) => e instanceof SupersededError);
  const w = await remote.estimate(input, { stages: "full" });
  let missing = null;
  try { await bodyfit.loadModel("./missing.bfmodel"); } catch (e) { missing = e.code; }
  out.textContent = JSON.stringify({
    ok: true, names: model.measurementNames.length, sex: model.sex,
    stature: r.achieved.stature, code, typeError, missing,
    superseded: await stale, first: (await first).requested.stature,
    same: w.positions.length === r.positions.length && w.positions.every((x, i) => x === r.positions[i]),
    explain: r.explain.waist_circumference.points.length > 0,
  });
  worker.dispose();
  model.dispose();
} catch (e) {
  out.textContent = JSON.stringify({ ok: false, error: String(e), stack: e.stack });
}
`;

test("bundled by Vite and run in headless Chromium: main thread and worker", async () => {
  const dir = mkdtempSync(join(tmpdir(), "bodyfit-browser-"));
  let server = null;
  let browser = null;
  try {
    const app = join(dir, "app");
    mkdirSync(app);
    writeFileSync(join(app, "index.html"), page);
    writeFileSync(join(app, "main.js"), main);
    symlinkSync(join(root, "node_modules"), join(app, "node_modules"));
    const outDir = join(dir, "dist");
    await build({
      root: app,
      base: "./",
      configFile: false,
      logLevel: "silent",
      build: { outDir, emptyOutDir: true },
    });
    copyFileSync(modelPath("female"), join(outDir, "female.bfmodel"));
    server = await startServer({ dir: outDir, port: 0 });
    browser = await chromium.launch({
      executablePath: "/usr/bin/chromium",
      headless: true,
      args: ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-dev-shm-usage"],
    });
    const tab = await browser.newPage();
    const errors = [];
    tab.on("pageerror", (e) => errors.push(String(e)));
    tab.on("console", (m) => {
      // The deliberate 404 of missing.bfmodel is the only console error allowed.
      if (m.type() === "error" && !/404/.test(m.text())) errors.push(m.text());
    });
    await tab.goto(server.url);
    await tab.waitForFunction(
      () => document.getElementById("out").textContent !== "running",
      null,
      {
        timeout: 120_000,
      },
    );
    const result = JSON.parse(await tab.textContent("#out"));
    assert.equal(result.ok, true, result.error + "\n" + result.stack);
    assert.equal(result.names, 24);
    assert.equal(result.sex, "female");
    assert.ok(Math.abs(result.stature - 1700) <= 4);
    assert.equal(result.code, "MeasurementOutOfRange");
    assert.equal(result.typeError, true);
    assert.equal(result.missing, "Io");
    assert.equal(result.superseded, true);
    assert.equal(result.first, 1600);
    assert.equal(result.same, true);
    assert.equal(result.explain, true);
    assert.deepEqual(errors, []);
  } finally {
    await browser?.close();
    await server?.close();
    rmSync(dir, { recursive: true, force: true });
  }
});
