// The wasm module computes what the native core computes: the same input through the native CLI
// (build/bin/bodyfit estimate) and through the package gives the same body — vertex by vertex
// from the CLI's OBJ — and the same report (linear within 1e-3 mm, full within 0.1 mm).
import { test } from "node:test";
import assert from "node:assert/strict";
import { execFile } from "node:child_process";
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { promisify } from "node:util";

import { createBodyfit } from "bodyfit";
import { cliPath, inputs, maxAbsDiff, modelPath } from "./helpers.mjs";

const run = promisify(execFile);

/** The vertex positions of an OBJ file, as written by the CLI. */
function objPositions(text) {
  const out = [];
  for (const line of text.split("\n"))
    if (line.startsWith("v ")) out.push(...line.slice(2).trim().split(/\s+/).map(Number));
  return Float64Array.from(out);
}

async function native(model, measurements, stages) {
  assert.ok(existsSync(cliPath), `the native CLI ${cliPath} is missing: build it (./dev test)`);
  const dir = mkdtempSync(join(tmpdir(), "bodyfit-native-"));
  try {
    writeFileSync(join(dir, "in.json"), JSON.stringify(measurements));
    const args = ["estimate", "--model", model, "--measurements", join(dir, "in.json")];
    args.push("--out", join(dir, "body.obj"), "--report", join(dir, "r.json"), "--stages", stages);
    await run(cliPath, args);
    return {
      positions: objPositions(readFileSync(join(dir, "body.obj"), "utf8")),
      report: JSON.parse(readFileSync(join(dir, "r.json"), "utf8")),
    };
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
}

const tolerance = { linear: 1e-3, full: 0.1 };

for (const sex of ["female", "male"])
  for (const stages of ["linear", "full"])
    test(`${sex}, ${stages}: wasm matches the native CLI within ${tolerance[stages]} mm`, async () => {
      const bodyfit = await createBodyfit();
      const path = modelPath(sex);
      const model = await bodyfit.loadModel(path);
      try {
        for (const [name, measurements] of Object.entries(inputs)) {
          const wasm = model.estimate(measurements, { stages, explain: false });
          const cli = await native(path, measurements, stages);
          // The OBJ has 9 significant digits: about 1e-4 mm on a 2 m body.
          const vertexDiff = maxAbsDiff(wasm.positions, cli.positions);
          assert.ok(
            vertexDiff <= tolerance[stages],
            `${name}: vertices differ by ${vertexDiff} mm`,
          );
          for (const [m, value] of Object.entries(cli.report.achieved))
            assert.ok(
              Math.abs(wasm.achieved[m] - value) <= tolerance[stages],
              `${name}: achieved ${m} ${wasm.achieved[m]} vs ${value}`,
            );
          for (const [m, p] of Object.entries(cli.report.predicted)) {
            assert.ok(Math.abs(wasm.predicted[m].mean - p.mean) <= 1e-6, `${name}: ${m} mean`);
            assert.ok(Math.abs(wasm.predicted[m].sd - p.sd) <= 1e-6, `${name}: ${m} sd`);
          }
          assert.deepEqual(wasm.requested, cli.report.requested);
          assert.equal(wasm.converged, cli.report.converged, name);
          assert.equal(wasm.warnings.length, cli.report.warnings.length, name);
          console.log(
            `${sex} ${stages} ${name}: max vertex difference ${vertexDiff.toExponential(2)} mm`,
          );
        }
      } finally {
        model.dispose();
      }
    });
