// Every error code, and the bad-input matrix: data errors are BodyfitError with a code and a
// message naming the field and its range; argument shapes are TypeError before reaching wasm.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFile } from "node:fs/promises";
import { join } from "node:path";

import { createBodyfit, BodyfitError, ERROR_CODES } from "bodyfit";
import { inputs, modelBytes, modelPath, root } from "./helpers.mjs";

/** The string literals of `export type BodyfitErrorCode = ...;` in index.d.ts. */
async function declaredCodes() {
  const dts = await readFile(join(root, "wasm/index.d.ts"), "utf8");
  const union = /export type BodyfitErrorCode =([^;]*);/.exec(dts);
  assert.ok(union, "index.d.ts declares BodyfitErrorCode");
  return [...union[1].matchAll(/"([A-Za-z]+)"/g)].map((m) => m[1]);
}

// InvalidArgument, MeasurementOutOfRange, ModelFormat, ModelVersion and Io come from inputs a
// caller controls and are each produced below. NoIntersection and OptimizationFailed arise inside
// an estimate on a body the model itself produces (the core reports them as warnings there);
// Topology and Cancelled come from core checks and callbacks this API does not expose. All reach
// JS the same way, through the one unwrap(), so the list itself is what is checked here.
test("the .d.ts code union, ERROR_CODES and the C++ enum are the same list", async () => {
  const bodyfit = await createBodyfit();
  const cpp = bodyfit.errorCodes();
  assert.deepEqual([...ERROR_CODES], cpp);
  assert.deepEqual(await declaredCodes(), cpp.slice(1)); // without 'Ok'
});

function expectBodyfitError(fn, code, ...patterns) {
  assert.throws(fn, (e) => {
    assert.ok(e instanceof BodyfitError, `expected BodyfitError, got ${e}`);
    assert.equal(e.code, code, e.message);
    for (const p of patterns) assert.match(e.message, p);
    return true;
  });
}

async function expectRejection(promise, code, ...patterns) {
  await assert.rejects(promise, (e) => {
    assert.ok(e instanceof BodyfitError, `expected BodyfitError, got ${e}`);
    assert.equal(e.code, code, e.message);
    for (const p of patterns) assert.match(e.message, p);
    return true;
  });
}

test("measurement values outside the plausible range: MeasurementOutOfRange naming field and range", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  const range = /plausible range \[\d+\.\d, \d+\.\d\]/;
  for (const value of [NaN, Infinity, -Infinity, -1, 0, 1e-9, 3000, 1e300, Number.MAX_VALUE])
    for (const stages of ["linear", "full"])
      expectBodyfitError(
        () => model.estimate({ stature: value }, { stages }),
        "MeasurementOutOfRange",
        /stature/,
        range,
        /mm/,
      );
  expectBodyfitError(
    () => model.estimate({ ...inputs.two, body_mass: 400 }),
    "MeasurementOutOfRange",
    /body_mass = 400\.0 kg/,
    /\[25\.0, 195\.0\] kg/,
  );
  // Every measurement has a range: just below it fails, at its bounds works.
  for (const m of model.measurements) {
    expectBodyfitError(
      () => model.estimate({ [m.name]: m.min * 0.99 }, { stages: "linear" }),
      "MeasurementOutOfRange",
      new RegExp(m.name),
    );
    for (const value of [m.min, m.max])
      assert.ok(model.estimate({ [m.name]: value }, { stages: "linear" }).positions.length > 0);
  }
  model.dispose();
});

test("unknown names and the empty object: InvalidArgument listing the valid names", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  expectBodyfitError(
    () => model.estimate({ stature: 1700, waist: 800 }),
    "InvalidArgument",
    /unknown measurement 'waist'/,
    /waist_circumference/,
  );
  expectBodyfitError(() => model.estimate({ "": 1 }), "InvalidArgument", /unknown measurement ''/);
  expectBodyfitError(() => model.estimate({}), "InvalidArgument", /no measurements/, /stature/);
  expectBodyfitError(
    () => model.estimate(inputs.two, { stages: "everything" }),
    "InvalidArgument",
    /stages 'everything'/,
    /linear, pca, full/,
  );
  for (const budget of [0, -5, NaN, Infinity])
    expectBodyfitError(
      () => model.estimate(inputs.two, { timeBudgetMs: budget }),
      "InvalidArgument",
      /timeBudgetMs/,
      /> 0/,
    );
  model.dispose();
});

test("wrong argument types are TypeErrors, thrown before anything reaches wasm", async () => {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  const before = bodyfit.memory();
  const notObjects = [undefined, null, 42, "stature=1700", [1700], new Float64Array(24), new Map()];
  for (const m of notObjects)
    assert.throws(() => model.estimate(m), TypeError, `measurements ${String(m)}`);
  for (const value of ["1700", null, undefined, true, 1700n, {}, [1700], new Float32Array(1)])
    assert.throws(
      () => model.estimate({ stature: value }),
      (e) =>
        e instanceof TypeError && /measurements\.stature must be a number \(mm\)/.test(e.message),
    );
  assert.throws(() => model.estimate({ body_mass: "60" }), /must be a number \(kg\)/);
  for (const options of [null, 42, "full", []])
    assert.throws(() => model.estimate(inputs.two, options), TypeError);
  assert.throws(() => model.estimate(inputs.two, { stages: 2 }), TypeError);
  assert.throws(() => model.estimate(inputs.two, { explain: "yes" }), TypeError);
  assert.throws(() => model.estimate(inputs.two, { timeBudgetMs: "5" }), TypeError);
  assert.throws(
    () => model.estimate(inputs.two, { stage: "full" }),
    /unknown estimate option 'stage'/,
  );
  assert.deepEqual(bodyfit.memory(), before);
  model.dispose();
});

test("model bytes: truncated, corrupted, foreign, wrong-typed arrays, missing files", async () => {
  const bodyfit = await createBodyfit();
  const bytes = await modelBytes("female");
  const before = bodyfit.memory().allocatedBytes;
  expectBodyfitError(() => bodyfit.loadModelBytes(new Uint8Array(0)), "ModelFormat", /truncated/);
  for (const n of [7, 100, 5000, bytes.length >> 1, bytes.length - 1])
    expectBodyfitError(() => bodyfit.loadModelBytes(bytes.subarray(0, n)), "ModelFormat");
  for (const at of [20, 5000, bytes.length >> 1, bytes.length - 2]) {
    const corrupt = bytes.slice();
    corrupt[at] ^= 0x5a;
    expectBodyfitError(() => bodyfit.loadModelBytes(corrupt), "ModelFormat");
  }
  const magic = bytes.slice();
  magic[0] = 0x58;
  expectBodyfitError(() => bodyfit.loadModelBytes(magic), "ModelFormat", /magic/);
  const version = bytes.slice();
  version[8] = 99;
  expectBodyfitError(() => bodyfit.loadModelBytes(version), "ModelVersion", /99/);
  const mesh = await readFile(join(root, "web/generated/default_body.bfm")).catch(() => null);
  if (mesh) expectBodyfitError(() => bodyfit.loadModelBytes(mesh), "ModelFormat", /magic/);
  assert.equal(bodyfit.memory().allocatedBytes, before, "a failed load frees what it allocated");

  for (const wrong of [
    new Float32Array(bytes.buffer, 0, 16),
    new Uint16Array(8),
    new DataView(bytes.buffer),
    [1, 2, 3],
    42,
    null,
    undefined,
    {},
  ]) {
    assert.throws(() => bodyfit.loadModelBytes(wrong), TypeError);
    await assert.rejects(bodyfit.loadModel(wrong), TypeError);
  }
  await assert.rejects(bodyfit.loadModel(""), TypeError);
  await expectRejection(
    bodyfit.loadModel(join(root, "data/models/no-such.bfmodel")),
    "Io",
    /no-such\.bfmodel/,
    /ENOENT/,
  );
  await expectRejection(
    bodyfit.loadModel(new URL("file:///nonexistent/female.bfmodel")),
    "Io",
    /nonexistent/,
  );
  await expectRejection(bodyfit.loadModel("http://127.0.0.1:9/female.bfmodel"), "Io", /fetch/);
});
