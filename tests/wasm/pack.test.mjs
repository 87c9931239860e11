// The package as integrators get it: `npm pack` wasm/, install the tarball into an empty folder
// (offline: it has no dependencies), then import it, estimate a body on the main thread and in
// a worker, and type-check a TypeScript user of it against the shipped index.d.ts.
import { test } from "node:test";
import assert from "node:assert/strict";
import { execFile } from "node:child_process";
import { mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { promisify } from "node:util";

import { modelPath, root } from "./helpers.mjs";

const run = promisify(execFile);

const smoke = `
import { createBodyfit, createBodyfitWorker, BodyfitError } from "bodyfit";
const bodyfit = await createBodyfit();
const model = await bodyfit.loadModel(process.env.MODEL);
const r = model.estimate({ stature: 1700, waist_circumference: 820 }, { stages: "full" });
let error = null;
try { model.estimate({ stature: 9000 }); } catch (e) { error = e instanceof BodyfitError && e.code; }
const worker = await createBodyfitWorker();
const remote = await worker.loadModel(process.env.MODEL);
const w = await remote.estimate({ stature: 1700, waist_circumference: 820 }, { stages: "full" });
worker.dispose();
console.log(JSON.stringify({
  names: model.measurementNames.length,
  vertices: r.positions.length / 3,
  stature: r.achieved.stature,
  error,
  same: w.positions.every((x, i) => x === r.positions[i]),
  resolved: import.meta.resolve("bodyfit"),
}));
model.dispose();
`;

const typed = `
import { createBodyfit, createBodyfitWorker, BodyfitError } from "bodyfit";
import type { EstimateResult, BodyfitErrorCode, WorkerModel } from "bodyfit";
const bodyfit = await createBodyfit();
const model = await bodyfit.loadModel("female.bfmodel");
const r: EstimateResult = model.estimate({ stature: 1700 }, { stages: "linear" });
const x: number = r.positions[0] + r.achieved.stature + r.predicted.body_mass.sd;
const code: BodyfitErrorCode | null = new BodyfitError("Io", "m").code;
console.log(x, code, model.measurements[0].allowance, r.explain.stature?.points.length);
const worker = await createBodyfitWorker({
  createWorker: () => new Worker(new URL("worker.js", import.meta.url), { type: "module" }),
});
const remote: WorkerModel = await worker.loadModel(new Uint8Array(8));
const p: Promise<EstimateResult> = remote.estimate({ stature: 1700 });
worker.onrestart = (n: number) => console.log(n, p);
`;

test("npm pack, install the tarball offline in an empty folder, import and estimate", async () => {
  const dir = mkdtempSync(join(tmpdir(), "bodyfit-pack-"));
  try {
    const { stdout: packed } = await run(
      "npm",
      ["pack", "--json", "--pack-destination", dir, "--loglevel=error"],
      { cwd: join(root, "wasm") },
    );
    const [info] = JSON.parse(packed);
    const files = info.files.map((f) => f.path).sort();
    for (const f of [
      "dist/bodyfit_core.mjs",
      "dist/bodyfit_core.wasm",
      "index.d.ts",
      "package.json",
    ])
      assert.ok(files.includes(f), `${f} in the tarball`);
    for (const f of ["src/index.js", "src/worker.js", "src/worker_client.js"])
      assert.ok(files.includes(f), `${f} in the tarball`);
    assert.ok(!files.some((f) => f.endsWith(".cpp") || f.includes("CMake")), files.join(", "));

    const app = join(dir, "app");
    await run("mkdir", ["-p", app]);
    writeFileSync(
      join(app, "package.json"),
      '{ "name": "smoke", "private": true, "type": "module" }',
    );
    await run(
      "npm",
      [
        "install",
        "--offline",
        "--no-audit",
        "--no-fund",
        "--loglevel=error",
        join(dir, info.filename),
      ],
      { cwd: app },
    );
    writeFileSync(join(app, "smoke.mjs"), smoke);
    const { stdout } = await run(process.execPath, ["smoke.mjs"], {
      cwd: app,
      env: { ...process.env, MODEL: modelPath("female") },
    });
    const out = JSON.parse(stdout);
    assert.equal(out.names, 24);
    assert.ok(out.vertices > 1000);
    assert.ok(Math.abs(out.stature - 1700) <= 4);
    assert.equal(out.error, "MeasurementOutOfRange");
    assert.equal(out.same, true);
    assert.ok(out.resolved.includes(join(app, "node_modules/bodyfit/")), out.resolved);

    writeFileSync(join(app, "typed.mts"), typed);
    await run(
      join(root, "node_modules/.bin/tsc"),
      ["--noEmit", "--strict", "--module", "nodenext", "--target", "es2022", "typed.mts"],
      { cwd: app },
    );
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
