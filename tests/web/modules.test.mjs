// The page's DOM-free modules under node, without a browser: unit conversion and parsing, the URL
// fragment format, allowance classes, ranges, presets, the measurements file format, and the page
// state with its test hook.
import { test } from "node:test";
import assert from "node:assert/strict";
import {
  unitOf,
  formatNumber,
  formatDelta,
  parseDisplay,
  toDisplay,
  fromDisplay,
} from "../../web/units.js";
import { encodeState, decodeState } from "../../web/url_state.js";
import {
  fitClass,
  rangeOf,
  labelOf,
  groupOf,
  quantise,
  quantiseWithin,
  acceptMeasurements,
} from "../../web/measurements.js";
import { kVerdicts } from "../../web/editor.js";
import { kPresets, presetValues } from "../../web/presets.js";
import { parseMeasurementsJson, kMeasurementsFormat } from "../../web/measurements_file.js";
import { createPageStatus, createUserState, recordTiming, mark } from "../../web/page_state.js";
import { installTestHook } from "../../web/test_hook.js";

const girth = { name: "waist_circumference", kind: "girth" };
const mass = { name: "body_mass", kind: "volume" };

test("units: lengths in cm or in, mass in kg or lb; conversions round-trip", () => {
  assert.equal(unitOf(girth, "metric"), "cm");
  assert.equal(unitOf(girth, "imperial"), "in");
  assert.equal(unitOf(mass, "metric"), "kg");
  assert.equal(unitOf(mass, "imperial"), "lb");
  assert.equal(formatNumber(1778, "in"), "70.0");
  assert.equal(formatNumber(70, "lb"), "154.3");
  for (const unit of ["cm", "in", "kg", "lb"]) {
    assert.ok(Math.abs(fromDisplay(toDisplay(123.456, unit), unit) - 123.456) < 1e-9, unit);
  }
  assert.equal(formatDelta(-12, "cm"), "−1.2 cm");
  assert.equal(formatDelta(0.01, "cm"), "±0.0 cm");
});

test("parsing what people type: plain decimal numbers only", () => {
  assert.equal(parseDisplay("82.4", "cm"), 824);
  assert.equal(parseDisplay(" 82,4 ", "cm"), 824);
  assert.equal(parseDisplay("70", "in"), 1778);
  assert.equal(parseDisplay(".5", "cm"), 5);
  for (const bad of ["", "abc", "1e3", "9..5", "1,2,3", "Infinity", "NaN", "12cm", "--1"]) {
    assert.equal(parseDisplay(bad, "cm"), null, JSON.stringify(bad));
  }
  assert.equal(parseDisplay("-5", "cm"), -50, "a sign parses; the range check refuses it");
});

test("ISO 20685-1 classes: within the allowance, near up to twice it, outside beyond", () => {
  assert.equal(fitClass(1000, 1009, 9), "within");
  assert.equal(fitClass(1000, 991, 9), "within");
  assert.equal(fitClass(1000, 1018, 9), "near");
  assert.equal(fitClass(1000, 1018.1, 9), "outside");
});

test("ranges: population mean ± 4 SD, narrowed by the model's plausible range", () => {
  const m = { populationMean: 900, populationSd: 100 };
  assert.deepEqual(rangeOf(m), { min: 500, max: 1300 });
  assert.deepEqual(rangeOf({ ...m, min: 600, max: 2000 }), { min: 600, max: 1300 });
  assert.equal(labelOf("waist_circumference"), "Waist circumference");
  assert.equal(groupOf(girth), "girths");
  assert.equal(groupOf(mass), "mass");
  assert.equal(groupOf({ kind: "geodesic" }), "lengths");
});

test("measurements from a link or file: known names within range are kept, the rest worded", () => {
  const model = [
    { ...girth, populationMean: 800, populationSd: 100 },
    { ...mass, populationMean: 70, populationSd: 10 },
  ];
  const values = { waist_circumference: 812.3456, body_mass: 300, wingspan: 1700 };
  const metric = acceptMeasurements(values, model, "metric");
  assert.deepEqual(metric.accepted, { waist_circumference: 812.35 }); // quantised to 0.01 mm
  assert.deepEqual(metric.problems, [
    "Body mass 300.0 kg is outside 30.0–110.0 kg",
    'unknown measurement "wingspan"',
  ]);
  const imperial = acceptMeasurements({ waist_circumference: 1300 }, model, "imperial");
  assert.deepEqual(imperial.accepted, {});
  assert.deepEqual(imperial.problems, ["Waist circumference 51.2 in is outside 15.7–47.2 in"]);
  assert.deepEqual(acceptMeasurements({}, model, "metric"), { accepted: {}, problems: [] });
});

test("URL fragment: state → text → the same state", () => {
  const order = ["stature", "waist_circumference", "body_mass"];
  const state = {
    sex: "male",
    units: "imperial",
    tapes: false,
    values: { stature: quantise(1778.004, "stature"), body_mass: quantise(81.6466, "body_mass") },
    included: new Set(["stature", "body_mass"]),
  };
  const hash = encodeState(state, order);
  assert.equal(hash, "#sex=male&units=imperial&tapes=0&m=stature:1778,body_mass:81.647");
  const back = decodeState(hash);
  assert.deepEqual(back, {
    problems: [],
    sex: "male",
    units: "imperial",
    tapes: false,
    measurements: { stature: 1778, body_mass: 81.647 },
  });
  assert.equal(decodeState(""), null);
  const bad = decodeState("#sex=robot&m=stature:abc,waist:,x:1:2,ok:5");
  assert.deepEqual(bad.measurements, { ok: 5 });
  assert.equal(bad.problems.length, 4);
});

test("presets are offsets in SD from the model's own population", () => {
  const measurements = [
    { name: "stature", populationMean: 1640, populationSd: 60 },
    { name: "chest_circumference", populationMean: 960, populationSd: 80 },
    { name: "not_in_presets", populationMean: 1, populationSd: 1 },
  ];
  assert.deepEqual(presetValues("average", measurements), {
    stature: 1640,
    chest_circumference: 960,
  });
  const tall = kPresets.find((p) => p.id === "tall");
  assert.equal(presetValues("tall", measurements).stature, 1640 + tall.z.stature * 60);
});

test("measurements file: ours, or a plain name → value object; anything else is refused", () => {
  const ours = { format: kMeasurementsFormat, sex: "female", measurements: { stature: 1700 } };
  assert.deepEqual(parseMeasurementsJson(JSON.stringify(ours)), {
    sex: "female",
    measurements: { stature: 1700 },
  });
  assert.deepEqual(parseMeasurementsJson('{"stature": 1700}'), {
    sex: undefined,
    measurements: { stature: 1700 },
  });
  for (const bad of [
    "nope",
    "[1,2]",
    "null",
    '{"stature": "tall"}',
    '{"format": "bodyfit measurements", "measurements": 3}',
  ]) {
    assert.throws(() => parseMeasurementsJson(bad), Error, bad);
  }
});

test("page state: a window of round-trip times, first-load marks kept once", () => {
  const status = createPageStatus();
  for (let i = 0; i < 60; i++) recordTiming(status.timings, "full", i);
  assert.equal(status.timings.full.length, 50);
  assert.equal(status.timings.full[0], 10, "the oldest are dropped");
  mark(status, "shown");
  const first = status.marks.shown;
  mark(status, "shown");
  assert.equal(status.marks.shown, first);
  assert.equal(createUserState().sex, "female");
});

test("test hook: a live, read-only view of the page status", () => {
  globalThis.window ??= {};
  const status = createPageStatus();
  const state = createUserState();
  state.included.add("stature");
  const engine = { pending: 2, restarts: 0, crashForTesting: () => true };
  let reruns = 0;
  const hook = installTestHook(status, {
    engine,
    state,
    viewer: () => null,
    model: () => ({ measurements: [{ name: "stature" }] }),
    runFull: () => reruns++,
  });
  assert.equal(window.__bodyfit, hook);
  assert.equal(hook.state, "loading");
  status.state = "ready";
  status.estimates = 3;
  assert.equal(hook.state, "ready");
  assert.equal(hook.estimates, 3);
  assert.equal(hook.pending, 2);
  assert.equal(hook.rendering, null);
  assert.deepEqual(hook.included(), ["stature"]);
  assert.deepEqual(hook.measurementInfo(), [{ name: "stature" }]);
  assert.throws(() => (hook.state = "error"), TypeError);
  assert.equal(hook.crashWorkerForTesting(), true);
  assert.equal(reruns, 1);
});

test("quantiseWithin: rounding the range's end never steps past it", () => {
  const range = { min: 345.6651, max: 552.9349 }; // mean ± 4 SD has any number of decimals
  assert.equal(quantise(552.9349, "knee_height"), 552.93);
  const upper = { min: 345.6651, max: 552.9351 };
  assert.equal(quantise(upper.max, "knee_height"), 552.94); // past the end: refused by the core
  assert.equal(quantiseWithin(upper.max, "knee_height", upper), 552.93);
  assert.equal(quantiseWithin(1e6, "knee_height", upper), 552.93);
  assert.equal(quantiseWithin(0, "knee_height", range), 345.67);
  assert.equal(quantiseWithin(400.123, "knee_height", range), 400.12);
  assert.equal(quantiseWithin(95.12345, "body_mass", { min: 30, max: 95.1234 }), 95.123);
});

test("verdicts: a word and a symbol of its own shape for each allowance class", () => {
  assert.deepEqual(Object.keys(kVerdicts).sort(), ["near", "outside", "within"]);
  const symbols = Object.values(kVerdicts).map((v) => v.symbol);
  assert.equal(new Set(symbols).size, 3);
  for (const [fit, { word }] of Object.entries(kVerdicts)) assert.equal(word, fit);
});
