// The size advisor's unit conversions and number parsing (wasm/src/advisor/units.js) against
// the exact definitions (1 in = 25.4 mm, 1 lb = 0.45359237 kg, 1 st = 14 lb), the sizing-only
// module against the full one (the same recommendation), and the how-to-measure pictures against
// the tool that draws them from the models' explain geometry.
import { test } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import {
  Formatter,
  heightFromMm,
  heightToMm,
  lengthFromMm,
  lengthToMm,
  parseLocaleNumber,
  weightFromKg,
  weightToKg,
} from "../../wasm/src/advisor/units.js";
import createSizingModule from "../../wasm/dist/bodyfit_sizing.mjs";
import { createBodyfit } from "../../wasm/src/index.js";
import { loadSizingJson } from "../../wasm/src/sizing.js";

const kRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");

test("heights: cm and ft + in, both ways", () => {
  assert.equal(heightToMm("cm", { cm: 172.5 }), 1725);
  assert.ok(Math.abs(heightToMm("ftin", { ft: 5, in: 9 }) - 69 * 25.4) < 1e-9);
  assert.ok(Math.abs(heightToMm("ftin", { ft: 6, in: NaN }) - 72 * 25.4) < 1e-9, "inches optional");
  assert.deepEqual(heightFromMm("ftin", 69 * 25.4), { ft: 5, in: 9 });
  assert.deepEqual(heightFromMm("ftin", 1753), { ft: 5, in: 9 }); // 69.02 in
  assert.deepEqual(heightFromMm("cm", 1753), { cm: 175 });
  for (let mm = 1400; mm <= 2100; mm += 7) {
    const f = heightFromMm("ftin", mm);
    assert.ok(Math.abs(heightToMm("ftin", f) - mm) <= 6.35 + 1e-9, `${mm} mm round trip`);
  }
});

test("weights: kg, lb and st + lb, both ways", () => {
  assert.ok(Math.abs(weightToKg("lb", { lb: 165 }) - 165 * 0.45359237) < 1e-12);
  assert.ok(Math.abs(weightToKg("stlb", { st: 11, lb: 11 }) - 165 * 0.45359237) < 1e-12);
  assert.deepEqual(weightFromKg("stlb", 165 * 0.45359237), { st: 11, lb: 11 });
  assert.deepEqual(weightFromKg("lb", 74.84), { lb: 165 });
  assert.deepEqual(weightFromKg("kg", 74.84), { kg: 75 });
});

test("tape lengths and locale numbers", () => {
  assert.equal(lengthToMm("in", 36), 914.4);
  assert.equal(lengthFromMm("in", 914.4), 36);
  assert.equal(lengthFromMm("cm", 917), 91.5);
  assert.equal(parseLocaleNumber("91,5", "de"), 91.5);
  assert.equal(parseLocaleNumber("91.5", "en"), 91.5);
  assert.ok(Number.isNaN(parseLocaleNumber("abc", "en")));
  assert.ok(Number.isNaN(parseLocaleNumber("", "en")));
  assert.ok(Number.isNaN(parseLocaleNumber("9 1 x", "en")));
  const f = new Formatter("de");
  assert.equal(f.height("ftin", 69 * 25.4), "5 ft 9 in");
  assert.equal(f.weight("stlb", 165 * 0.45359237), "11 st 11 lb");
  assert.equal(f.length("cm", 917), "91,5 cm");
});

test("the sizing-only module recommends exactly as the full module", async () => {
  const dist = path.join(kRoot, "wasm/dist");
  const small = await createSizingModule({
    wasmBinary: fs.readFileSync(path.join(dist, "bodyfit_sizing.wasm")),
  });
  const full = await createBodyfit();
  const text = fs.readFileSync(path.join(dist, "sizing/female.json"), "utf8");
  const chart = fs.readFileSync(path.join(kRoot, "data/size-charts/womens-tops.json"), "utf8");
  const a = loadSizingJson(small, text);
  const b = full.loadSizingJson(text);
  const entered = { stature: 1650, body_mass: 61, chest_circumference: 905 };
  const ra = a.recommend(a.parseChart(chart), entered, { fit: "regular" });
  const rb = b.recommend(b.parseChart(chart), entered, { fit: "regular" });
  assert.deepEqual(ra, rb);
  assert.throws(() => a.parseChart("{}"), { name: "BodyfitError", code: "SizeChart" });
});

test("how_to_measure.js is what the tool draws from the models", () => {
  const out = execFileSync(
    "node",
    [path.join(kRoot, "tools/advisor/how_to_measure.mjs"), "--check"],
    {
      encoding: "utf8",
    },
  );
  assert.match(out, /up to date/);
});
