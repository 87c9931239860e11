// The package's main-thread API on the default models: every export, the model's facts, the
// estimate result, explain geometry, dispose, and memory that stays flat.
import { test } from "node:test";
import assert from "node:assert/strict";

import * as pkg from "bodyfit";
import { createBodyfit } from "bodyfit";
import { inputs, modelBytes, modelPath } from "./helpers.mjs";

const KINDS = ["height", "euclidean", "geodesic", "girth", "volume"];

test("the entry exports exactly the documented names", () => {
  assert.deepEqual(Object.keys(pkg).sort(), [
    "BodyfitError",
    "ERROR_CODES",
    "SupersededError",
    "WorkerCrashedError",
    "createBodyfit",
    "createBodyfitWorker",
  ]);
  for (const Class of [pkg.BodyfitError, pkg.SupersededError, pkg.WorkerCrashedError]) {
    const e = Class === pkg.BodyfitError ? new Class("Io", "m") : new Class("m");
    assert.ok(e instanceof Error);
    assert.equal(e.name, Class.name);
    assert.equal(typeof e.code, "string");
  }
  assert.equal(new pkg.SupersededError().code, "Superseded");
  assert.equal(new pkg.WorkerCrashedError("x").code, "WorkerCrashed");
  assert.ok(Object.isFrozen(pkg.ERROR_CODES));
});

test("the package's subpath exports resolve", async () => {
  const { createRequire } = await import("node:module");
  const resolve = (s) => import.meta.resolve(s);
  assert.match(resolve("bodyfit"), /wasm\/src\/index\.js$/);
  assert.match(resolve("bodyfit/worker"), /wasm\/src\/worker\.js$/);
  const require = createRequire(import.meta.url);
  assert.equal(require("bodyfit/package.json").name, "bodyfit");
});

test("both default models load from a path, a file URL and bytes, with 24 measurements", async () => {
  const bodyfit = await createBodyfit();
  for (const sex of ["female", "male"]) {
    const fromPath = await bodyfit.loadModel(modelPath(sex));
    const fromUrl = await bodyfit.loadModel(new URL(`file://${modelPath(sex)}`));
    const bytes = await modelBytes(sex);
    const fromBytes = bodyfit.loadModelBytes(bytes);
    const fromBuffer = await bodyfit.loadModel(bytes.buffer);
    for (const model of [fromPath, fromUrl, fromBytes, fromBuffer]) {
      assert.equal(model.sex, sex);
      assert.equal(model.measurementNames.length, 24);
      assert.equal(model.measurementNames[0], "stature");
      assert.equal(model.measurementNames[23], "body_mass");
      assert.ok(model.vertexCount > 1000);
      assert.equal(model.faces.length, 3 * model.triangleCount);
      assert.ok(model.faces instanceof Uint32Array);
      assert.ok(model.faces.every((i) => i < model.vertexCount));
      assert.ok(model.components > 0);
      assert.equal(model.disposed, false);
    }
    assert.deepEqual(fromPath.measurements, fromBytes.measurements);
    for (const model of [fromPath, fromUrl, fromBytes, fromBuffer]) model.dispose();
  }
});

test("measurement info: kind, unit, allowance, population statistics and range per measurement", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  assert.deepEqual(
    model.measurements.map((m) => m.name),
    [...model.measurementNames],
  );
  model.measurements.forEach((m, i) => {
    assert.equal(m.index, i);
    assert.ok(KINDS.includes(m.kind), m.kind);
    assert.ok(m.description.length > 5, m.name);
    assert.equal(m.unit, m.name === "body_mass" ? "kg" : "mm");
    assert.ok(m.allowance > 0 && m.allowance <= 10, `${m.name} allowance ${m.allowance}`);
    assert.ok(m.populationSd > 0, m.name);
    assert.ok(m.min < m.populationMean && m.populationMean < m.max, m.name);
  });
  const byName = Object.fromEntries(model.measurements.map((m) => [m.name, m]));
  assert.equal(byName.stature.kind, "height");
  assert.equal(byName.waist_circumference.kind, "girth");
  assert.equal(byName.body_mass.kind, "volume");
  // A female population: mean stature 1.5–1.75 m, mean mass 50–85 kg.
  assert.ok(byName.stature.populationMean > 1500 && byName.stature.populationMean < 1750);
  assert.ok(byName.body_mass.populationMean > 50 && byName.body_mass.populationMean < 85);
  assert.ok(Object.isFrozen(model.measurements) && Object.isFrozen(model.measurements[0]));
  model.dispose();
});

test("estimate returns drawable arrays, requested/achieved/predicted, explain, timings", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  for (const stages of ["linear", "pca", "full"]) {
    const r = model.estimate(inputs.two, { stages });
    assert.equal(r.stages, stages);
    assert.ok(r.positions instanceof Float32Array);
    assert.ok(r.normals instanceof Float32Array);
    assert.ok(r.indices instanceof Uint32Array);
    assert.equal(r.positions.length, 3 * model.vertexCount);
    assert.equal(r.normals.length, 3 * model.vertexCount);
    assert.deepEqual(r.indices, model.faces);
    assert.notEqual(r.indices.buffer, model.faces.buffer);
    assert.ok(r.positions.every(Number.isFinite));
    for (let v = 0; v < model.vertexCount; v++) {
      const [x, y, z] = r.normals.subarray(3 * v, 3 * v + 3);
      assert.ok(Math.abs(Math.hypot(x, y, z) - 1) < 1e-5, `normal ${v}`);
    }
    assert.deepEqual(r.requested, inputs.two);
    assert.deepEqual(Object.keys(r.achieved).sort(), [...model.measurementNames].sort());
    assert.deepEqual(
      Object.keys(r.predicted).sort(),
      model.measurementNames.filter((n) => !(n in inputs.two)).sort(),
    );
    for (const p of Object.values(r.predicted)) assert.ok(p.sd > 0 && Number.isFinite(p.mean));
    for (const key of ["linear", "pca", "full", "measure", "prepare", "explain", "total"])
      assert.ok(r.timings[key] >= 0, key);
    assert.ok(Array.isArray(r.warnings));
    assert.equal(typeof r.converged, "boolean");
    assert.ok(Number.isInteger(r.iterations.pca) && Number.isInteger(r.iterations.full));
    // The body really has its achieved values: stature is the y extent (feet on y = 0).
    let maxY = -Infinity;
    let minY = Infinity;
    for (let i = 1; i < r.positions.length; i += 3) {
      maxY = Math.max(maxY, r.positions[i]);
      minY = Math.min(minY, r.positions[i]);
    }
    assert.ok(Math.abs(maxY - minY - r.achieved.stature) < 1, `${maxY - minY} vs stature`);
    if (stages !== "linear") {
      // Stage 1 and 2 drive the given measurements to within their allowances.
      assert.ok(Math.abs(r.achieved.stature - 1700) <= 4, `stature ${r.achieved.stature}`);
      assert.ok(Math.abs(r.achieved.waist_circumference - 820) <= 9);
    }
  }
  model.dispose();
});

test("explain: the geometry of every measurement, in mm, consistent with its value", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  const r = model.estimate(inputs.five, { stages: "full" });
  assert.deepEqual(Object.keys(r.explain).sort(), [...model.measurementNames].sort());
  for (const info of model.measurements) {
    const e = r.explain[info.name];
    assert.equal(e.name, info.name);
    assert.equal(e.kind, info.kind);
    assert.ok(Math.abs(e.value - r.achieved[info.name]) < 1e-6, info.name);
    assert.ok(e.points instanceof Float32Array);
    assert.equal(e.points.length % 3, 0);
    assert.equal(e.closed, info.kind === "girth");
    const pts = e.points;
    const p = (i) => [pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]];
    const n = pts.length / 3;
    let length = 0;
    for (let i = 1; i < n; i++) length += Math.hypot(...p(i).map((c, k) => c - p(i - 1)[k]));
    if (info.kind === "girth") {
      assert.ok(n >= 3);
      length += Math.hypot(...p(0).map((c, k) => c - p(n - 1)[k]));
      assert.ok(Math.abs(length - e.value) < 0.05, `${info.name}: loop ${length} vs ${e.value}`);
      assert.equal(e.plane.origin.length, 3);
      assert.ok(Math.abs(Math.hypot(...e.plane.normal) - 1) < 1e-9);
    } else {
      assert.equal(e.plane, null);
    }
    if (info.kind === "geodesic" || info.kind === "euclidean" || info.kind === "height")
      assert.ok(Math.abs(length - e.value) < 0.05, `${info.name}: ${length} vs ${e.value}`);
    if (info.kind === "volume") assert.equal(n, 0);
  }
  const plain = model.estimate(inputs.five, { stages: "full", explain: false });
  assert.deepEqual(plain.explain, {});
  assert.deepEqual(plain.positions, r.positions);
  model.dispose();
});

test("a time budget still gives a whole, finite body", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  const r = model.estimate(inputs.ten, { stages: "full", timeBudgetMs: 1 });
  assert.equal(r.positions.length, 3 * model.vertexCount);
  assert.ok(r.positions.every(Number.isFinite));
  assert.ok(r.converged || r.warnings.length > 0, "not converged says why");
  model.dispose();
});

test("the mean body comes with the model", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("male"));
  const { positions, normals, indices, vertexCount, triangleCount } = model.meanBody;
  assert.equal(positions.length, 3 * model.vertexCount);
  assert.equal(normals.length, 3 * model.vertexCount);
  assert.deepEqual(indices, model.faces);
  assert.equal(vertexCount, model.vertexCount);
  assert.equal(triangleCount, model.triangleCount);
  model.dispose();
});

test("dispose frees the model; later calls are BodyfitError 'InvalidArgument'", async () => {
  const bodyfit = await createBodyfit();
  const before = bodyfit.memory().allocatedBytes;
  const model = await bodyfit.loadModel(modelPath("female"));
  assert.ok(bodyfit.memory().allocatedBytes > before + 1e6);
  model.dispose();
  model.dispose(); // idempotent
  assert.equal(model.disposed, true);
  assert.equal(bodyfit.memory().allocatedBytes, before);
  assert.throws(
    () => model.estimate(inputs.two),
    (e) =>
      e instanceof pkg.BodyfitError && e.code === "InvalidArgument" && /disposed/.test(e.message),
  );
});

test("wasm memory is flat over 2000 estimates (heap size and malloc'd bytes)", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  const sets = Object.values(inputs);
  for (let i = 0; i < 20; i++) model.estimate(sets[i % 3], { stages: i % 2 ? "full" : "linear" });
  const warm = bodyfit.memory();
  for (let i = 0; i < 2000; i++) {
    // Mostly linear (fast), every 50th a full estimate with explain; and some errors.
    const stages = i % 50 === 0 ? "full" : "linear";
    model.estimate(sets[i % 3], { stages, explain: i % 50 === 0 });
    if (i % 100 === 0) assert.throws(() => model.estimate({ stature: -1 }), pkg.BodyfitError);
  }
  const after = bodyfit.memory();
  console.log(`memory after warm-up ${JSON.stringify(warm)}, after 2000: ${JSON.stringify(after)}`);
  assert.equal(after.heapBytes, warm.heapBytes);
  assert.equal(after.allocatedBytes, warm.allocatedBytes);
  model.dispose();
});
