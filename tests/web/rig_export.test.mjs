// The rigged exports and the rig itself, checked by code nobody here wrote: the Khronos glTF
// validator (0 errors and 0 warnings on the rigged GLB, 0 errors on the VRM), three's GLTFLoader
// (one SkinnedMesh whose rest pose is its bind pose; a 45° turn of the left upper arm moves the
// hand by the arc it should and no vertex without arm weight), and @pixiv/three-vrm's loader (the
// VRM loads, the 15 required humanoid bones exist, arms along ±x within 5°, feet on y = 0).
// Runs in node on the wasm package and the web app's own modules (web/rig.js, rig_export.js).
import { test, before } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import path from "node:path";
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { VRMLoaderPlugin } from "@pixiv/three-vrm";
import validator from "gltf-validator";
import { createBodyfit } from "../../wasm/src/index.js";
import { modelBytes, inputs } from "../wasm/helpers.mjs";
import { exportRiggedGlb, exportVrm, vrmMeta } from "../../web/rig_export.js";
import { applyPose, bakePose, skinnedBody, kPoses } from "../../web/rig.js";
import { kResultsDir } from "./helpers.mjs";

// GLTFExporter's binary path reads its Blob with FileReader, which node does not have.
if (typeof globalThis.FileReader === "undefined") {
  globalThis.FileReader = class {
    readAsArrayBuffer(blob) {
      blob.arrayBuffer().then((result) => {
        this.result = result;
        this.onloadend?.({ target: this });
        this.onload?.({ target: this });
      });
    }
  };
}

let model, body;

before(async () => {
  const bodyfit = await createBodyfit();
  model = bodyfit.loadModelBytes(await modelBytes("female"));
  body = model.estimate(inputs.five, { stages: "full" });
});

function parse(buffer, plugins = []) {
  const loader = new GLTFLoader();
  for (const p of plugins) loader.register(p);
  return new Promise((resolve, reject) => loader.parseAsync(buffer, "").then(resolve, reject));
}

async function validate(buffer) {
  return validator.validateBytes(new Uint8Array(buffer), { maxIssues: 50 });
}

function issuesText(report) {
  return report.issues.messages.map((m) => `${m.severity} ${m.code} ${m.pointer}: ${m.message}`);
}

test("the model carries a rig and estimate returns its joints", () => {
  assert.ok(model.rig, "data/models/female.bfmodel has a rig (bodyfit rig-model)");
  const j = model.rig.bones.length;
  assert.ok(j >= 53 && j <= 55, `${j} bones`);
  assert.equal(body.joints.length, 3 * j);
  assert.equal(model.rig.skinJoints.length, 4 * model.vertexCount);
  for (let v = 0; v < model.vertexCount; v++) {
    let sum = 0;
    for (let k = 0; k < 4; k++) sum += model.rig.skinWeights[4 * v + k];
    assert.equal(sum, 255, `vertex ${v} weights sum`);
  }
  const joints = model.joints(body.positions);
  assert.deepEqual(Array.from(joints), Array.from(body.joints));
});

test("rigged GLB: validator 0 errors 0 warnings; GLTFLoader reloads rest = bind pose", async (t) => {
  const glb = await exportRiggedGlb(body, model.rig, body.joints);
  fs.mkdirSync(kResultsDir, { recursive: true });
  fs.writeFileSync(path.join(kResultsDir, "bodyfit-rigged.glb"), Buffer.from(glb));
  const report = await validate(glb);
  t.diagnostic(
    `rigged GLB ${glb.byteLength} bytes; validator: ${report.issues.numErrors} errors, ` +
      `${report.issues.numWarnings} warnings, ${report.issues.numInfos} infos`,
  );
  assert.equal(report.issues.numErrors, 0, issuesText(report).join("\n"));
  assert.equal(report.issues.numWarnings, 0, issuesText(report).join("\n"));

  const gltf = await parse(glb);
  const skinned = [];
  gltf.scene.traverse((o) => o.isSkinnedMesh && skinned.push(o));
  assert.equal(skinned.length, 1, "one SkinnedMesh");
  const mesh = skinned[0];
  assert.equal(mesh.skeleton.bones.length, model.rig.bones.length);
  gltf.scene.updateMatrixWorld(true);
  mesh.skeleton.update();
  // Rest pose = bind pose: every skinned vertex where the file put it, in metres.
  const v = new THREE.Vector3();
  let worst = 0;
  for (let i = 0; i < mesh.geometry.attributes.position.count; i++) {
    mesh.getVertexPosition(i, v);
    for (let c = 0; c < 3; c++)
      worst = Math.max(worst, Math.abs(v.getComponent(c) - body.positions[3 * i + c] * 0.001));
  }
  t.diagnostic(`rest vs bind pose: max ${worst.toExponential(2)} m`);
  assert.ok(worst < 1e-6, `rest pose differs from the bind pose by ${worst} m`);

  // Left upper arm 45° about z (the arm lifts): the hand joint moves on a circle around the
  // shoulder; vertices without any weight on the left arm chain stay put.
  const bones = new Map(mesh.skeleton.bones.map((b) => [b.name, b]));
  const shoulder = bones.get("leftUpperArm").getWorldPosition(new THREE.Vector3());
  const handBefore = bones.get("leftHand").getWorldPosition(new THREE.Vector3());
  const before = [];
  for (let i = 0; i < mesh.geometry.attributes.position.count; i++)
    before.push(mesh.getVertexPosition(i, new THREE.Vector3()));
  bones.get("leftUpperArm").quaternion.setFromAxisAngle(new THREE.Vector3(0, 0, 1), Math.PI / 4);
  gltf.scene.updateMatrixWorld(true);
  mesh.skeleton.update();
  const handAfter = bones.get("leftHand").getWorldPosition(new THREE.Vector3());
  const radius = handBefore.distanceTo(shoulder);
  const chordExpected = 2 * radius * Math.sin(Math.PI / 8);
  // Only the part of the shoulder→hand vector across the z axis turns.
  const across = Math.hypot(handBefore.x - shoulder.x, handBefore.y - shoulder.y);
  const chord = handAfter.distanceTo(handBefore);
  t.diagnostic(
    `hand moved ${(chord * 1000).toFixed(1)} mm (arc chord ${(2 * across * Math.sin(Math.PI / 8) * 1000).toFixed(1)} mm, radius ${(radius * 1000).toFixed(0)} mm)`,
  );
  assert.ok(Math.abs(chord - 2 * across * Math.sin(Math.PI / 8)) < 1e-6, "hand on the arc");
  assert.ok(chord <= chordExpected + 1e-9);
  assert.ok(Math.abs(handAfter.distanceTo(shoulder) - radius) < 1e-6, "distance kept");
  const armChain = new Set();
  mesh.skeleton.bones.forEach((b, i) => {
    for (let x = b; x && x.isBone; x = x.parent) if (x.name === "leftUpperArm") armChain.add(i);
  });
  const skinIndex = mesh.geometry.attributes.skinIndex,
    skinWeight = mesh.geometry.attributes.skinWeight;
  let moved = 0,
    movedWithoutArm = 0;
  for (let i = 0; i < before.length; i++) {
    const now = mesh.getVertexPosition(i, new THREE.Vector3());
    let armWeight = 0;
    for (let k = 0; k < 4; k++)
      if (armChain.has(skinIndex.getComponent(i, k))) armWeight += skinWeight.getComponent(i, k);
    const d = now.distanceTo(before[i]);
    if (d > 1e-7) moved++;
    if (armWeight === 0 && d > 1e-7) movedWithoutArm++;
  }
  t.diagnostic(
    `45° left upper arm: ${moved} vertices moved, ${movedWithoutArm} without arm weight`,
  );
  assert.ok(moved > 500);
  assert.equal(movedWithoutArm, 0);
});

test("VRM 1.0: validator 0 errors; three-vrm loads it, 15 required bones, T-pose, feet on y=0", async (t) => {
  const meta = vrmMeta({ name: "test avatar", authors: ["bodyfit test"] });
  const vrmBytes = await exportVrm(body, model.rig, body.joints, meta);
  fs.writeFileSync(path.join(kResultsDir, "bodyfit-avatar.vrm"), Buffer.from(vrmBytes));
  const report = await validate(vrmBytes);
  t.diagnostic(
    `VRM ${vrmBytes.byteLength} bytes; validator: ${report.issues.numErrors} errors, ` +
      `${report.issues.numWarnings} warnings (${issuesText(report).slice(0, 5).join("; ")})`,
  );
  assert.equal(report.issues.numErrors, 0, issuesText(report).join("\n"));

  const gltf = await parse(vrmBytes, [(parser) => new VRMLoaderPlugin(parser)]);
  const vrm = gltf.userData.vrm;
  assert.ok(vrm, "three-vrm made a VRM");
  assert.equal(vrm.meta.metaVersion, "1");
  assert.equal(vrm.meta.name, "test avatar");
  assert.match(vrm.meta.thirdPartyLicenses, /MakeHuman.*CC0/);
  const required = [
    "hips",
    "spine",
    "head",
    "leftUpperLeg",
    "leftLowerLeg",
    "leftFoot",
    "rightUpperLeg",
    "rightLowerLeg",
    "rightFoot",
    "leftUpperArm",
    "leftLowerArm",
    "leftHand",
    "rightUpperArm",
    "rightLowerArm",
    "rightHand",
  ];
  for (const name of required) assert.ok(vrm.humanoid.getRawBoneNode(name), `bone ${name}`);
  const bones = Object.keys(vrm.humanoid.humanBones).filter((n) => vrm.humanoid.getRawBoneNode(n));
  t.diagnostic(`${bones.length} humanoid bones`);
  vrm.scene.updateMatrixWorld(true);
  const at = (name) => vrm.humanoid.getRawBoneNode(name).getWorldPosition(new THREE.Vector3());
  for (const [side, sign] of [
    ["left", 1],
    ["right", -1],
  ]) {
    for (const [a, b] of [
      ["UpperArm", "LowerArm"],
      ["LowerArm", "Hand"],
    ]) {
      const d = at(side + b)
        .sub(at(side + a))
        .normalize();
      const angle = THREE.MathUtils.radToDeg(Math.acos(Math.min(1, d.x * sign)));
      t.diagnostic(`${side}${a} ${angle.toFixed(2)}° from ${sign > 0 ? "+" : "-"}x`);
      assert.ok(angle < 5, `${side}${a} is ${angle}° off the x axis`);
    }
  }
  const box = new THREE.Box3().setFromObject(vrm.scene);
  let minY = Infinity;
  vrm.scene.traverse((o) => {
    if (!o.isSkinnedMesh) return;
    const v = new THREE.Vector3();
    for (let i = 0; i < o.geometry.attributes.position.count; i++)
      minY = Math.min(minY, o.getVertexPosition(i, v).applyMatrix4(o.matrixWorld).y);
  });
  t.diagnostic(`lowest vertex y = ${minY.toExponential(2)} m, height ${box.max.y.toFixed(3)} m`);
  assert.ok(Math.abs(minY) < 1e-4, `feet at y = ${minY}`);
});

test("every pose: skinned vertices finite, feet stay on the floor", () => {
  for (const name of Object.keys(kPoses)) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(body.positions.slice(), 3));
    geometry.setIndex(new THREE.BufferAttribute(body.indices.slice(), 1));
    const mesh = skinnedBody(geometry, new THREE.MeshBasicMaterial(), model.rig, body.joints);
    applyPose(mesh.skeleton, name);
    const baked = bakePose(mesh).attributes.position.array;
    let minY = Infinity;
    for (let i = 0; i < baked.length; i++) assert.ok(Number.isFinite(baked[i]));
    for (let i = 1; i < baked.length; i += 3) minY = Math.min(minY, baked[i]);
    assert.ok(Math.abs(minY) < 40, `${name}: lowest vertex at ${minY} mm`);
  }
});
