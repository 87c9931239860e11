// The rig's goals (issue 17): joints for a body ≤ 0.2 ms in wasm, model file growth ≤ 300 KB per
// sex, a pose switch well inside one frame (16.7 ms). Run: node bench/rig_bench.mjs
//   BENCH_REPS=n   timed repetitions (default 200)
// Prints medians of one run. The pose switch is web/rig.js applyPose plus the skeleton's matrix
// update, the work the viewer does on a switch before its one render.
import { readFileSync } from "node:fs";
import { join } from "node:path";
import * as THREE from "three";
import { createBodyfit } from "../wasm/src/index.js";
import { applyPose, kPoses, skinnedBody } from "../web/rig.js";

const root = new URL("..", import.meta.url).pathname;
const reps = Number(process.env.BENCH_REPS ?? 200);
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

/** Bytes of the rig's arrays and header in a model file (what rig-model adds). */
function rigBytes(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const headerLength = view.getUint32(12, true);
  const headerText = new TextDecoder().decode(bytes.subarray(16, 16 + headerLength));
  const header = JSON.parse(headerText);
  let total = header.rig ? JSON.stringify({ rig: header.rig }).length : 0;
  for (const a of header.arrays) if (a.name.startsWith("rig_")) total += a.bytes;
  return total;
}

const bodyfit = await createBodyfit();
for (const sex of ["female", "male"]) {
  const bytes = new Uint8Array(readFileSync(join(root, `data/models/${sex}.bfmodel`)));
  const model = bodyfit.loadModelBytes(bytes);
  if (!model.rig) throw new Error(`${sex}.bfmodel has no rig (bodyfit rig-model)`);
  const body = model.estimate({ stature: 1700, waist_circumference: 820 }, { stages: "full" });
  for (let i = 0; i < 20; i++) model.joints(body.positions);
  const times = [];
  for (let i = 0; i < reps; i++) {
    const t0 = performance.now();
    model.joints(body.positions);
    times.push(performance.now() - t0);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(body.positions, 3));
  geometry.setIndex(new THREE.BufferAttribute(body.indices, 1));
  const mesh = skinnedBody(geometry, new THREE.MeshBasicMaterial(), model.rig, body.joints);
  const poses = Object.keys(kPoses);
  const switchTimes = [];
  for (let i = 0; i < reps; i++) {
    const t0 = performance.now();
    applyPose(mesh.skeleton, poses[i % poses.length]);
    mesh.updateMatrixWorld(true);
    mesh.skeleton.update();
    switchTimes.push(performance.now() - t0);
  }
  console.log(
    `${sex}: joints (wasm call incl. copy of ${body.positions.length} floats) median ` +
      `${median(times).toFixed(3)} ms; rig section ${(rigBytes(bytes) / 1024).toFixed(1)} KB ` +
      `(${model.rig.bones.length} bones); pose switch median ${median(switchTimes).toFixed(3)} ms`,
  );
  model.dispose();
}
