// The size recommendation through the package (index.d.ts: Sizing, SizeChart): a sizing model
// from a loaded mesh model and from its bodyfit-sizing/1 text, a small inline chart, the
// recommendation's structure and sanity, typed errors, determinism, dispose, and the worker.
import { test } from "node:test";
import assert from "node:assert/strict";
import { execFile, spawnSync } from "node:child_process";
import { existsSync, mkdtempSync, readFileSync, readdirSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { pathToFileURL } from "node:url";
import { promisify } from "node:util";

import { createBodyfit, createBodyfitWorker, BodyfitError, SupersededError } from "bodyfit";
import { cliPath, modelPath, root } from "./helpers.mjs";

const run = promisify(execFile);

/** Women's tops in cm, bust primary: a shop-style chart with 6 cm steps and open ends. */
export const topsChart = {
  format: "bodyfit-sizechart/1",
  name: "test tops",
  garment: "top",
  sex: "female",
  size_system: "EU",
  unit: "cm",
  dimensions: [
    { measurement: "chest_circumference", role: "primary" },
    { measurement: "waist_circumference", role: "secondary" },
    { measurement: "hip_circumference", role: "secondary" },
  ],
  sizes: [
    ["XS", [null, 82], [60, 68], [84, 92]],
    ["S", [82, 88], [66, 74], [90, 98]],
    ["M", [88, 94], [72, 80], [96, 104]],
    ["L", [94, 100], [78, 86], [102, 110]],
    ["XL", [100, null], [84, 94], [108, 118]],
  ].map(([label, chest, waist, hip]) => ({
    label,
    body: { chest_circumference: chest, waist_circumference: waist, hip_circumference: hip },
  })),
};

const clone = (value) => JSON.parse(JSON.stringify(value));
const middle = (chart, label) => {
  const { lo, hi } = chart.info.sizes.find((s) => s.label === label).body.chest_circumference;
  return (lo + hi) / 2;
};

async function setup() {
  const bodyfit = await createBodyfit();
  const model = await bodyfit.loadModel(modelPath("female"));
  const sizing = model.sizing();
  return { bodyfit, model, sizing };
}

function checkStructure(r, chart, sizing, entered) {
  assert.deepEqual(Object.keys(r), [
    "best",
    "runnerUp",
    "between",
    "decidingZone",
    "noSizeFits",
    "sizes",
    "askNext",
    "posterior",
  ]);
  const labels = chart.info.sizes.map((s) => s.label);
  assert.deepEqual(
    r.sizes.map((s) => s.label),
    labels,
  );
  const sum = r.sizes.reduce((a, s) => a + s.probability, 0);
  assert.ok(Math.abs(sum - 1) <= 1e-9, `probabilities sum to ${sum}`);
  const best = r.sizes.find((s) => s.label === r.best);
  for (const s of r.sizes) {
    assert.ok(s.probability >= 0 && s.probability <= 1);
    assert.ok(best.probability >= s.probability, `${s.label} beats the best ${r.best}`);
    assert.equal(s.zones.length, chart.info.dimensions.length);
    s.zones.forEach((z, d) => {
      assert.equal(z.measurement, chart.info.dimensions[d].measurement);
      assert.equal(z.entered, z.measurement in entered);
      assert.ok(Number.isFinite(z.predicted) && z.sd >= 0);
      assert.ok(["tight", "slightly_tight", "good", "slightly_loose", "loose"].includes(z.level));
      assert.ok(z.insideProbability >= 0 && z.insideProbability <= 1);
    });
  }
  if (r.runnerUp !== null) assert.notEqual(r.runnerUp, r.best);
  assert.deepEqual(Object.keys(r.posterior), [...sizing.measurementNames]);
  for (const [name, value] of Object.entries(entered))
    assert.ok(Math.abs(r.posterior[name].mean - value) < 0.05 * value, name);
}

test("a sizing model from a mesh model: its catalogue, a chart, a sane recommendation", async () => {
  const { model, sizing } = await setup();
  try {
    assert.equal(sizing.sex, "female");
    assert.deepEqual([...sizing.measurementNames], [...model.measurementNames]);
    sizing.measurements.forEach((m, i) => {
      const info = model.measurements[i];
      assert.equal(m.name, info.name);
      assert.equal(m.unit, info.unit);
      assert.equal(m.description, info.description);
      assert.equal(m.min, info.min);
      assert.equal(m.max, info.max);
      assert.ok(m.entrySd > 0, m.name);
      assert.equal(typeof m.askable, "boolean");
      assert.ok(Math.abs(m.populationMean - info.populationMean) <= 1e-3 * info.populationMean);
      assert.ok(m.populationSd > 0);
    });
    assert.ok(sizing.measurements.some((m) => m.askable));
    assert.equal(typeof sizing.provenance, "object");

    const chart = sizing.parseChart(topsChart);
    assert.equal(chart.info.unit, "cm");
    assert.equal(chart.info.primary, "chest_circumference");
    assert.deepEqual(chart.info.sizes[2].body.chest_circumference, { lo: 880, hi: 940 });
    assert.deepEqual(chart.info.sizes[0].body.chest_circumference, { lo: null, hi: 820 });
    assert.ok(Object.isFrozen(chart.info));

    const hw = { stature: 1650, body_mass: 62 };
    const r = sizing.recommend(chart, hw, { fit: "regular" });
    checkStructure(r, chart, sizing, hw);
    assert.ok(r.askNext.length >= 1 && r.askNext.length <= 3);
    for (const a of r.askNext) {
      assert.ok(!(a.measurement in hw));
      assert.ok(sizing.measurements.find((m) => m.name === a.measurement).askable);
      assert.ok(a.expectedTopProbability > 0 && a.expectedTopProbability <= 1);
    }

    // The primary girth in the middle of M's interval makes M the best, with P > 0.5.
    const chest = middle(chart, "M");
    const entered = { ...hw, chest_circumference: chest };
    const m = sizing.recommend(chart, entered);
    checkStructure(m, chart, sizing, entered);
    assert.equal(m.best, "M");
    assert.ok(m.sizes.find((s) => s.label === "M").probability > 0.5);
    assert.equal(m.noSizeFits, null);
    // The same for each closed size.
    for (const label of ["S", "L"]) {
      const other = sizing.recommend(chart, { chest_circumference: middle(chart, label) });
      assert.equal(other.best, label);
    }
    // A bust far beyond a chart whose largest size is closed above: no size fits, above it (an
    // open end has no beyond).
    const open = sizing.recommend(chart, { chest_circumference: 1500, waist_circumference: 1300 });
    assert.equal(open.best, "XL");
    assert.equal(open.noSizeFits, null);
    const closedChart = clone(topsChart);
    closedChart.sizes[4].body.chest_circumference = [100, 106];
    const closed = sizing.parseChart(closedChart);
    const huge = sizing.recommend(closed, { chest_circumference: 1500, waist_circumference: 1300 });
    closed.dispose();
    assert.equal(huge.best, "XL");
    assert.deepEqual(Object.keys(huge.noSizeFits), ["end", "zone", "byMm"]);
    assert.equal(huge.noSizeFits.end, "above_largest");
    assert.equal(huge.noSizeFits.zone, "chest_circumference");

    // Options: no ask-next, in-stock sizes only, exact entries, a fit preference.
    assert.deepEqual(sizing.recommend(chart, entered, { askNext: false }).askNext, []);
    const stocked = sizing.recommend(chart, entered, { inStock: ["L", "XL"] });
    assert.ok(["L", "XL"].includes(stocked.best));
    const mFit = stocked.sizes.find((s) => s.label === "M");
    assert.equal(mFit.inStock, false);
    assert.equal(mFit.probability, 0);
    const exact = sizing.recommend(chart, entered, { entrySd: 0 });
    assert.equal(exact.posterior.chest_circumference.sd, 0);
    assert.ok(m.posterior.chest_circumference.sd > 0);
    const tight = sizing.recommend(chart, entered, { fit: "tight" });
    const loose = sizing.recommend(chart, entered, { fit: "loose" });
    const order = chart.info.sizes.map((s) => s.label);
    assert.ok(order.indexOf(tight.best) <= order.indexOf(loose.best));
    chart.dispose();
  } finally {
    sizing.dispose();
    model.dispose();
  }
});

test("a sizing model from its bodyfit-sizing/1 text, path, URL or bytes equals the model's", async () => {
  const { bodyfit, model, sizing } = await setup();
  const dir = mkdtempSync(join(tmpdir(), "bodyfit-sizing-"));
  try {
    const text = sizing.toJson();
    const parsed = JSON.parse(text);
    assert.equal(parsed.format, "bodyfit-sizing/1");
    assert.equal(parsed.measurements.length, 24);
    const path = join(dir, "female.sizing.json");
    writeFileSync(path, text);
    const sources = [
      text,
      parsed,
      path,
      pathToFileURL(path),
      new TextEncoder().encode(text),
      new TextEncoder().encode(text).buffer,
    ];
    const chart = sizing.parseChart(JSON.stringify(topsChart));
    const input = { stature: 1700, body_mass: 66, waist_circumference: 780 };
    const reference = sizing.recommend(chart, input);
    for (const source of sources) {
      const loaded = await bodyfit.loadSizing(source);
      try {
        assert.equal(loaded.toJson(), text);
        assert.deepEqual(loaded.measurements, sizing.measurements);
        // A chart parsed by one sizing model works with an equal one.
        assert.deepEqual(loaded.recommend(chart, input), reference);
        const own = loaded.parseChart(topsChart);
        assert.deepEqual(loaded.recommend(own, input), reference);
        own.dispose();
      } finally {
        loaded.dispose();
      }
    }
    const sync = bodyfit.loadSizingJson(text);
    assert.deepEqual(sync.recommend(chart, input), reference);
    sync.dispose();
    // The sizing model outlives its mesh model.
    model.dispose();
    assert.deepEqual(sizing.recommend(chart, input), reference);
    assert.throws(
      () => model.sizing(),
      (e) =>
        e instanceof BodyfitError && e.code === "InvalidArgument" && /disposed/.test(e.message),
    );
    chart.dispose();
  } finally {
    rmSync(dir, { recursive: true, force: true });
    sizing.dispose();
    model.dispose();
  }
});

test("the shipped sizing files and example charts: loaded, equal to the models', sane", async () => {
  const bodyfit = await createBodyfit();
  for (const sex of ["female", "male"]) {
    const model = await bodyfit.loadModel(modelPath(sex));
    const own = model.sizing();
    const shipped = await bodyfit.loadSizing(join(root, `data/sizing/${sex}.json`));
    try {
      // data/sizing/<sex>.json is what `bodyfit sizing` writes from data/models/<sex>.bfmodel.
      assert.equal(shipped.toJson(), own.toJson(), `data/sizing/${sex}.json is stale`);
      assert.equal(shipped.sex, sex);
      for (const file of readdirSync(join(root, "data/size-charts"))) {
        const text = readFileSync(join(root, "data/size-charts", file), "utf8");
        if (JSON.parse(text).sex !== sex) continue;
        const chart = shipped.parseChart(text);
        const { primary } = chart.info;
        // On the charts built from ANSUR II (secondaries on their regression on the primary) the
        // middle of each closed primary interval makes that size the best. Not on the shop's
        // hand-written chart, whose secondaries may outvote the primary.
        const built = JSON.parse(text).source?.startsWith("bodyfit size-charts");
        for (const size of built ? chart.info.sizes : []) {
          const { lo, hi } = size.body[primary];
          if (lo === null || hi === null) continue;
          const entered = { [primary]: (lo + hi) / 2 };
          const r = shipped.recommend(chart, entered, { entrySd: 0, askNext: false });
          checkStructure(r, chart, shipped, entered);
          assert.equal(r.best, size.label, `${file}: ${primary} ${(lo + hi) / 2} mm`);
        }
        const r = shipped.recommend(chart, { stature: 1700, body_mass: 70 });
        checkStructure(r, chart, shipped, { stature: 1700, body_mass: 70 });
        assert.deepEqual(r, own.recommend(chart, { stature: 1700, body_mass: 70 }));
        chart.dispose();
      }
    } finally {
      shipped.dispose();
      own.dispose();
      model.dispose();
    }
  }
});

test("the same input twice gives the identical recommendation", async () => {
  const { model, sizing } = await setup();
  try {
    const chart = sizing.parseChart(topsChart);
    const input = { stature: 1620, body_mass: 58, hip_circumference: 990 };
    const a = sizing.recommend(chart, input, { fit: "loose" });
    sizing.recommend(chart, { stature: 1800 }); // something else between
    const b = sizing.recommend(chart, input, { fit: "loose" });
    assert.equal(JSON.stringify(b), JSON.stringify(a));
    const other = sizing.parseChart(topsChart);
    assert.equal(
      JSON.stringify(sizing.recommend(other, input, { fit: "loose" })),
      JSON.stringify(a),
    );
    chart.dispose();
    other.dispose();
  } finally {
    sizing.dispose();
    model.dispose();
  }
});

test("bad measurements and options: TypeError for shapes, BodyfitError with its code", async () => {
  const { model, sizing } = await setup();
  try {
    const chart = sizing.parseChart(topsChart);
    const is = (code, pattern) => (e) =>
      e instanceof BodyfitError && e.code === code && pattern.test(e.message);
    assert.throws(
      () => sizing.recommend(chart, { stature: 3000 }),
      is("MeasurementOutOfRange", /stature.*3000.*plausible range/),
    );
    assert.throws(
      () => sizing.recommend(chart, { chest_circumference: NaN }),
      is("MeasurementOutOfRange", /chest_circumference/),
    );
    assert.throws(() => sizing.recommend(chart, { bust: 900 }), is("InvalidArgument", /'bust'/));
    assert.throws(
      () => sizing.recommend(chart, {}, { fit: "snug" }),
      is("InvalidArgument", /snug/),
    );
    assert.throws(
      () => sizing.recommend(chart, {}, { inStock: ["XXL"] }),
      is("InvalidArgument", /XXL/),
    );
    assert.throws(
      () => sizing.recommend(chart, {}, { inStock: [] }),
      is("InvalidArgument", /empty/),
    );
    assert.throws(
      () => sizing.recommend(chart, {}, { entrySd: -1 }),
      is("InvalidArgument", /entrySd/),
    );
    assert.throws(() => sizing.recommend(topsChart, {}), TypeError);
    assert.throws(() => sizing.recommend(chart, { stature: "1700" }), TypeError);
    assert.throws(() => sizing.recommend(chart, null), TypeError);
    assert.throws(() => sizing.recommend(chart, {}, { fit: 1 }), TypeError);
    assert.throws(() => sizing.recommend(chart, {}, { inStock: "M" }), TypeError);
    assert.throws(() => sizing.recommend(chart, {}, { inStock: [1] }), TypeError);
    assert.throws(() => sizing.recommend(chart, {}, { entrySd: "5" }), TypeError);
    assert.throws(() => sizing.recommend(chart, {}, { askNext: 1 }), TypeError);
    assert.throws(() => sizing.recommend(chart, {}, { stages: "full" }), TypeError);
    assert.throws(() => sizing.recommend(chart, {}, "regular"), TypeError);
    // An empty entry is the population's answer.
    assert.equal(typeof sizing.recommend(chart, {}).best, "string");
    chart.dispose();
  } finally {
    sizing.dispose();
    model.dispose();
  }
});

test("bad charts are SizeChart errors naming the exact field", async () => {
  const { bodyfit, model, sizing } = await setup();
  try {
    const is = (pattern) => (e) =>
      e instanceof BodyfitError && e.code === "SizeChart" && pattern.test(e.message);
    const reversed = clone(topsChart);
    reversed.sizes[2].body.chest_circumference = [94, 88];
    assert.throws(
      () => sizing.parseChart(reversed),
      is(/^sizes\[2\]\.body\.chest_circumference: interval \[94, 88\] is reversed/),
    );
    const unknown = clone(topsChart);
    unknown.dimensions[1].measurement = "bust_point";
    assert.throws(() => sizing.parseChart(unknown), is(/dimensions\[1\]\.measurement.*bust_point/));
    const overlapping = clone(topsChart);
    overlapping.sizes[3].body.chest_circumference = [92, 100];
    assert.throws(
      () => sizing.parseChart(overlapping),
      is(/sizes\[3\]\.body\.chest_circumference/),
    );
    const unit = clone(topsChart);
    unit.unit = "ft";
    assert.throws(() => sizing.parseChart(unit), is(/^unit: /));
    const duplicate = clone(topsChart);
    duplicate.sizes[1].label = "XS";
    assert.throws(() => sizing.parseChart(duplicate), is(/sizes\[1\]\.label/));
    assert.throws(() => sizing.parseChart("{ not json"), is(/./));
    assert.throws(() => sizing.parseChart(42), TypeError);
    assert.throws(() => sizing.parseChart([topsChart]), TypeError);
    // A chart for men with a women's sizing model parses, and recommending is InvalidArgument.
    const men = clone(topsChart);
    men.sex = "male";
    const menChart = sizing.parseChart(men);
    assert.throws(
      () => sizing.recommend(menChart, {}),
      (e) => e instanceof BodyfitError && e.code === "InvalidArgument" && /male/.test(e.message),
    );
    menChart.dispose();
    // A chart meeting a sizing model without one of its dimensions: InvalidArgument.
    const file = JSON.parse(sizing.toJson());
    const i = file.measurements.findIndex((m) => m.name === "hip_circumference");
    file.measurements.splice(i, 1);
    file.mean.splice(i, 1);
    file.covariance.splice(i, 1);
    for (const row of file.covariance) row.splice(i, 1);
    const reduced = bodyfit.loadSizingJson(file);
    const chart = sizing.parseChart(topsChart);
    assert.throws(
      () => reduced.recommend(chart, {}),
      (e) =>
        e instanceof BodyfitError &&
        e.code === "InvalidArgument" &&
        /hip_circumference/.test(e.message),
    );
    assert.throws(() => reduced.parseChart(topsChart), is(/hip_circumference/));
    reduced.dispose();
    chart.dispose();
    // Bad sizing files are ModelFormat errors naming the field; bad sources TypeError or Io.
    await assert.rejects(
      bodyfit.loadSizing({ ...file, format: "bodyfit-sizing/9" }),
      (e) => e instanceof BodyfitError && e.code === "ModelFormat" && /format/.test(e.message),
    );
    await assert.rejects(
      bodyfit.loadSizing('{"format": "bodyfit-sizing/1"}'),
      (e) => e instanceof BodyfitError && e.code === "ModelFormat",
    );
    await assert.rejects(bodyfit.loadSizing(42), TypeError);
    await assert.rejects(bodyfit.loadSizing(null), TypeError);
    await assert.rejects(
      bodyfit.loadSizing("/no/such/sizing.json"),
      (e) => e instanceof BodyfitError && e.code === "Io" && /sizing/.test(e.message),
    );
  } finally {
    sizing.dispose();
    model.dispose();
  }
});

test("dispose frees sizing models and charts; later calls are InvalidArgument", async () => {
  const { bodyfit, model, sizing: first } = await setup();
  try {
    // Warm: the engine's fixed draws are allocated once, on the first recommendation.
    const warmChart = first.parseChart(topsChart);
    first.recommend(warmChart, { stature: 1650 });
    warmChart.dispose();
    first.dispose();
    const before = bodyfit.memory().allocatedBytes;
    for (let round = 0; round < 3; round++) {
      const sizing = model.sizing();
      const text = sizing.toJson();
      const loaded = bodyfit.loadSizingJson(text);
      const chart = loaded.parseChart(topsChart);
      for (let i = 0; i < 5; i++) loaded.recommend(chart, { stature: 1650 + i, body_mass: 60 });
      assert.throws(() => sizing.parseChart({ format: "nope" }), BodyfitError);
      chart.dispose();
      chart.dispose(); // idempotent
      assert.equal(chart.disposed, true);
      assert.throws(
        () => loaded.recommend(chart, {}),
        (e) => e instanceof BodyfitError && e.code === "InvalidArgument" && /chart/.test(e.message),
      );
      const again = loaded.parseChart(topsChart);
      loaded.dispose();
      assert.equal(loaded.disposed, true);
      assert.throws(
        () => loaded.recommend(again, {}),
        (e) =>
          e instanceof BodyfitError && e.code === "InvalidArgument" && /sizing/.test(e.message),
      );
      assert.throws(() => loaded.toJson(), BodyfitError);
      assert.throws(() => loaded.parseChart(topsChart), BodyfitError);
      again.dispose();
      sizing.dispose();
      sizing.dispose();
    }
    assert.equal(bodyfit.memory().allocatedBytes, before);
  } finally {
    model.dispose();
  }
});

test("through the worker: the same recommendations, typed errors, latest wins, restarts", async () => {
  const { sizing: local, model } = await setup();
  const worker = await createBodyfitWorker();
  try {
    const localChart = local.parseChart(topsChart);
    const input = { stature: 1680, body_mass: 64, chest_circumference: 905 };
    const expected = local.recommend(localChart, input, {
      fit: "regular",
      inStock: ["S", "M", "L"],
    });

    const remoteModel = await worker.loadModel(modelPath("female"));
    const fromModel = await remoteModel.sizing();
    const fromText = await worker.loadSizing(local.toJson());
    assert.equal(fromModel.toJson(), local.toJson());
    assert.deepEqual(fromModel.measurements, local.measurements);
    assert.deepEqual(fromModel.measurementNames, local.measurementNames);
    assert.equal(fromText.sex, "female");
    const chart = await fromText.parseChart(topsChart);
    assert.deepEqual(chart.info, localChart.info);
    for (const s of [fromModel, fromText])
      assert.deepEqual(
        await s.recommend(chart, input, { fit: "regular", inStock: ["S", "M", "L"] }),
        expected,
      );

    // Errors cross typed.
    await assert.rejects(fromText.recommend(chart, { stature: "1" }), TypeError);
    await assert.rejects(fromText.recommend(localChart, {}), TypeError);
    await assert.rejects(
      fromText.recommend(chart, { stature: 3000 }),
      (e) =>
        e instanceof BodyfitError &&
        e.code === "MeasurementOutOfRange" &&
        /stature/.test(e.message),
    );
    const reversed = clone(topsChart);
    reversed.sizes[2].body.chest_circumference = [94, 88];
    await assert.rejects(
      fromText.parseChart(reversed),
      (e) =>
        e instanceof BodyfitError &&
        e.code === "SizeChart" &&
        /sizes\[2\]\.body\.chest_circumference/.test(e.message),
    );
    await assert.rejects(worker.loadSizing("{}"), (e) => e.code === "ModelFormat");
    await assert.rejects(worker.loadSizing(42), TypeError);

    // Latest wins per sizing model: the middle one never runs.
    const statures = [1600, 1650, 1700];
    const outcomes = await Promise.allSettled(
      statures.map((stature) => fromText.recommend(chart, { stature })),
    );
    assert.equal(outcomes[0].status, "fulfilled");
    assert.ok(outcomes[1].reason instanceof SupersededError);
    assert.deepEqual(outcomes[2].value, local.recommend(localChart, { stature: 1700 }));

    // After a crash the sizing models and charts are loaded again, with the same answers; a
    // chart whose sizing model was disposed is parsed again with that model's text.
    const orphan = await fromModel.parseChart(topsChart);
    fromModel.dispose();
    await assert.rejects(fromModel.recommend(chart, input), (e) => e.code === "InvalidArgument");
    await worker._crashForTesting();
    assert.equal(worker.restarts, 1);
    assert.deepEqual(
      await fromText.recommend(chart, input, { fit: "regular", inStock: ["S", "M", "L"] }),
      expected,
    );
    assert.deepEqual(await fromText.recommend(orphan, { stature: 1700 }), outcomes[2].value);
    chart.dispose();
    await assert.rejects(fromText.recommend(chart, {}), (e) => e.code === "InvalidArgument");
    fromText.dispose();
    assert.throws(() => fromText.toJson(), BodyfitError);
    localChart.dispose();
  } finally {
    worker.dispose();
    local.dispose();
    model.dispose();
  }
});

// Native against wasm: the CLI's `bodyfit size` prints recommendationToJson, the package returns
// it parsed; the engine's draws come from its own fixed-seed generator, so the two agree.
const cliSkip = !existsSync(cliPath)
  ? `the native CLI ${cliPath} is missing: build it (cmake --build build) to compare with it`
  : !/\bsize --chart\b/.test(spawnSync(cliPath, ["--help"], { encoding: "utf8" }).stdout ?? "")
    ? `${cliPath} has no 'size' command: rebuild it from a tree with 'bodyfit size'`
    : false;

test("wasm recommendations match the native CLI's `bodyfit size`", { skip: cliSkip }, async () => {
  const bodyfit = await createBodyfit();
  const dir = mkdtempSync(join(tmpdir(), "bodyfit-size-native-"));
  const inlinePath = join(dir, "chart.json");
  writeFileSync(inlinePath, JSON.stringify(topsChart));
  const shippedChart = (name) => join(root, "data/size-charts", name);
  // [sex, chart file, measurements, options]
  const cases = [
    ["female", inlinePath, { stature: 1650, body_mass: 62 }, {}],
    [
      "female",
      inlinePath,
      { stature: 1650, body_mass: 62, chest_circumference: 910 },
      { fit: "tight" },
    ],
    [
      "female",
      inlinePath,
      { chest_circumference: 960, hip_circumference: 1040 },
      { inStock: ["M", "L"] },
    ],
    [
      "female",
      inlinePath,
      { stature: 1720, waist_circumference: 800 },
      { fit: "loose", entrySd: 5 },
    ],
    ["female", shippedChart("womens-tops.json"), { stature: 1630, body_mass: 60 }, {}],
    [
      "female",
      shippedChart("shop-womens-tops.json"),
      { chest_circumference: 930 },
      { askNext: false },
    ],
    ["male", shippedChart("mens-shirts.json"), { stature: 1780, body_mass: 82 }, {}],
    [
      "male",
      shippedChart("mens-trousers.json"),
      { waist_circumference: 880, stature: 1800 },
      { fit: "loose" },
    ],
  ];
  try {
    for (const [i, [sex, chartPath, measurements, options]] of cases.entries()) {
      const model = await bodyfit.loadModel(modelPath(sex));
      const sizing = model.sizing();
      const sizingPath = join(dir, `${sex}.sizing.json`);
      writeFileSync(sizingPath, sizing.toJson());
      const chart = sizing.parseChart(readFileSync(chartPath, "utf8"));
      const input = join(dir, `in${i}.json`);
      writeFileSync(input, JSON.stringify(measurements));
      const wasm = sizing.recommend(chart, measurements, options);
      chart.dispose();
      sizing.dispose();
      model.dispose();
      for (const source of [
        ["--model", modelPath(sex)],
        ["--sizing", sizingPath],
      ]) {
        const args = ["size", "--chart", chartPath, ...source, "--measurements", input];
        if (options.fit) args.push("--fit", options.fit);
        if (options.inStock) args.push("--in-stock", options.inStock.join(","));
        if (options.entrySd !== undefined) args.push("--entry-sd", String(options.entrySd));
        if (options.askNext === false) args.push("--ask-next", "0");
        const { stdout } = await run(cliPath, args);
        const native = JSON.parse(stdout);
        const what = `case ${i} ${source[0]}`;
        assert.equal(native.best, wasm.best, what);
        assert.equal(native.runnerUp, wasm.runnerUp, what);
        assert.equal(native.between, wasm.between, what);
        assert.deepEqual(
          native.sizes.map((s) => s.label),
          wasm.sizes.map((s) => s.label),
        );
        native.sizes.forEach((s, k) => {
          const w = wasm.sizes[k];
          assert.ok(Math.abs(s.probability - w.probability) <= 0.002, `${what} ${s.label}`);
          s.zones.forEach((z, d) =>
            assert.ok(
              Math.abs(z.predicted - w.zones[d].predicted) <= 0.05,
              `${what} ${z.measurement}`,
            ),
          );
        });
        for (const [name, p] of Object.entries(native.posterior)) {
          assert.ok(Math.abs(p.mean - wasm.posterior[name].mean) <= 0.05, `${what} ${name}`);
          assert.ok(Math.abs(p.sd - wasm.posterior[name].sd) <= 0.05, `${what} ${name} sd`);
        }
        // Ask-next: the same expected top probabilities (its order could flip on a near tie).
        assert.equal(native.askNext.length, wasm.askNext.length, what);
        for (const a of native.askNext) {
          const w = wasm.askNext.find((b) => b.measurement === a.measurement);
          if (w) assert.ok(Math.abs(a.expectedTopProbability - w.expectedTopProbability) <= 0.002);
        }
      }
    }
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
