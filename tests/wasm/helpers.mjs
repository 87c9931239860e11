// Shared by the wasm package tests: where the models and the native CLI are.
import { existsSync } from "node:fs";
import { readFile } from "node:fs/promises";
import { join } from "node:path";

export const root = new URL("../../", import.meta.url).pathname;
export const cliPath = join(root, "build/bin/bodyfit");

/**
 * The default model of a sex: data/models/<sex>.bfmodel, or BODYFIT_MODEL_DIR/<sex>.bfmodel when
 * that is set (development before the default models are committed). A missing model fails the
 * test that needs it, with a message saying which file; nothing is skipped.
 */
export function modelPath(sex = "female") {
  const dir = process.env.BODYFIT_MODEL_DIR ?? join(root, "data/models");
  const path = join(dir, `${sex}.bfmodel`);
  if (!existsSync(path))
    throw new Error(
      `model ${path} is missing: the default models are built by 'bodyfit build-models' ` +
        `(or set BODYFIT_MODEL_DIR to a folder holding female.bfmodel and male.bfmodel)`,
    );
  return path;
}

export async function modelBytes(sex = "female") {
  return new Uint8Array(await readFile(modelPath(sex)));
}

/** Largest |a[i] − b[i]|. */
export function maxAbsDiff(a, b) {
  if (a.length !== b.length) throw new Error(`lengths differ: ${a.length} vs ${b.length}`);
  let max = 0;
  for (let i = 0; i < a.length; i++) max = Math.max(max, Math.abs(a[i] - b[i]));
  return max;
}

/** A few realistic inputs (mm, kg), used across the tests. */
export const inputs = {
  two: { stature: 1700, waist_circumference: 820 },
  five: {
    stature: 1650,
    chest_circumference: 900,
    waist_circumference: 760,
    hip_circumference: 1000,
    body_mass: 62,
  },
  ten: {
    stature: 1720,
    crotch_height: 800,
    arm_length: 600,
    shoulder_breadth: 390,
    neck_circumference: 340,
    chest_circumference: 960,
    waist_circumference: 820,
    hip_circumference: 1040,
    thigh_circumference: 600,
    body_mass: 70,
  },
};
