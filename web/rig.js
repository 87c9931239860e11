// The body as a posable avatar (docs/rigging.md): a three.js SkinnedMesh on the model's humanoid
// skeleton, and the poses the viewer offers. Pure three.js (no DOM), so the exports and the node
// tests use the same code.
//
// Bind pose = rest pose: MakeHuman's A-pose with every bone's rotation identity and each bone at
// its joint (bone positions are offsets from the parent's joint). A pose is a set of aims — "this
// bone's segment (to the joint of `child`) points along `to`" in body axes (+x the body's left,
// +y up, +z forward) — solved parents first, so it fits every body's proportions.
import * as THREE from "three";

/** The poses the viewer offers, by id: label and aims. */
export const kPoses = {
  rest: { label: "Rest (A-pose)", aims: [] },
  tpose: { label: "T-pose", aims: symmetric(tPoseAims()) },
  relaxed: {
    label: "Arms relaxed",
    aims: symmetric([
      ["UpperArm", "LowerArm", [0.17, -1, 0.02]],
      ["LowerArm", "Hand", [0.1, -1, 0.16]],
      ["Hand", "MiddleProximal", [0.05, -1, 0.12]],
    ]),
  },
  walk: {
    label: "Walking",
    aims: [
      ["leftUpperLeg", "leftLowerLeg", [0.06, -1, 0.42]],
      ["leftLowerLeg", "leftFoot", [0.02, -1, 0.12]],
      ["rightUpperLeg", "rightLowerLeg", [-0.06, -1, -0.3]],
      ["rightLowerLeg", "rightFoot", [-0.02, -1, -0.62]],
      ["leftUpperArm", "leftLowerArm", [0.14, -1, -0.32]],
      ["leftLowerArm", "leftHand", [0.1, -1, -0.12]],
      ["rightUpperArm", "rightLowerArm", [-0.14, -1, 0.3]],
      ["rightLowerArm", "rightHand", [-0.08, -1, 0.62]],
    ],
  },
};

/** VRM's T-pose (VRM 1.0 humanoid: arms along ±x, palms down): upper arm, forearm and hand. */
function tPoseAims() {
  return [
    ["UpperArm", "LowerArm", [1, 0, 0]],
    ["LowerArm", "Hand", [1, 0, 0]],
    ["Hand", "MiddleProximal", [1, 0, 0]],
  ];
}

// ["UpperArm", child, [x, y, z]] (left side) → the left aim and its mirror image on the right.
function symmetric(aims) {
  const out = [];
  for (const [bone, child, [x, y, z]] of aims) {
    out.push([`left${bone}`, `left${child}`, [x, y, z]]);
    out.push([`right${bone}`, `right${child}`, [-x, y, z]]);
  }
  return out;
}

export function isPose(name) {
  return Object.hasOwn(kPoses, name);
}

/**
 * The skeleton of `rig` (Model.rig) placed on `joints` (Float32Array xyz per bone), in the units
 * of the joints times `scale`. Returns { bones, skeleton, root }.
 */
export function buildSkeleton(rig, joints, scale = 1) {
  const bones = rig.bones.map((name) => {
    const bone = new THREE.Bone();
    bone.name = name;
    return bone;
  });
  rig.parents.forEach((p, b) => {
    const x = joints[3 * b] * scale,
      y = joints[3 * b + 1] * scale,
      z = joints[3 * b + 2] * scale;
    if (p < 0) bones[b].position.set(x, y, z);
    else {
      bones[b].position.set(
        x - joints[3 * p] * scale,
        y - joints[3 * p + 1] * scale,
        z - joints[3 * p + 2] * scale,
      );
      bones[p].add(bones[b]);
    }
  });
  const root = bones[rig.parents.indexOf(-1)];
  root.updateMatrixWorld(true);
  return { bones, skeleton: new THREE.Skeleton(bones), root };
}

/** skinIndex (u8 joints) and skinWeight (u8 normalised, sums 255) attributes of `rig`. */
export function addSkinAttributes(geometry, rig) {
  geometry.setAttribute("skinIndex", new THREE.Uint8BufferAttribute(rig.skinJoints, 4));
  geometry.setAttribute("skinWeight", new THREE.Uint8BufferAttribute(rig.skinWeights, 4, true));
  return geometry;
}

/**
 * A SkinnedMesh of `geometry` (positions in the joints' units × scale) bound in the rest pose.
 * The root bone is a child of the mesh (so the mesh carries its skeleton around the scene).
 */
export function skinnedBody(geometry, material, rig, joints, scale = 1) {
  addSkinAttributes(geometry, rig);
  const mesh = new THREE.SkinnedMesh(geometry, material);
  const { skeleton, root } = buildSkeleton(rig, joints, scale);
  mesh.add(root);
  mesh.updateMatrixWorld(true);
  mesh.bind(skeleton);
  mesh.frustumCulled = false; // the posed body leaves the rest pose's bounds
  return mesh;
}

/** Moves every bone of `skeleton` back to the rest pose (identity rotations). */
export function resetPose(skeleton) {
  for (const bone of skeleton.bones) bone.quaternion.identity();
}

/**
 * Puts `skeleton` (built by buildSkeleton) into pose `name`, then lowers or raises the whole body
 * so its lowest foot or toe joint stays at its rest height (the body keeps standing on the floor).
 */
export function applyPose(skeleton, name) {
  const pose = kPoses[name] ?? kPoses.rest;
  resetPose(skeleton);
  const byName = new Map(skeleton.bones.map((b) => [b.name, b]));
  const root = skeleton.bones.find((b) => !b.parent || !b.parent.isBone);
  root.position.copy(root.userData.restPosition ?? root.position);
  root.userData.restPosition = root.position.clone();
  root.updateMatrixWorld(true);
  const restFloor = lowestFoot(byName);
  const parentWorld = new THREE.Quaternion();
  const segment = new THREE.Vector3();
  const target = new THREE.Vector3();
  const aimRotation = new THREE.Quaternion();
  for (const [boneName, childName, to] of pose.aims) {
    const bone = byName.get(boneName),
      child = byName.get(childName);
    if (!bone || !child) continue;
    bone.parent.updateMatrixWorld(true);
    bone.parent.getWorldQuaternion(parentWorld);
    // The segment in world axes with this bone still at identity: the parent's rotation of the
    // child's rest offset (summed up the chain from bone to child).
    segment.set(0, 0, 0);
    for (let b = child; b !== bone; b = b.parent) segment.add(b.position);
    segment.applyQuaternion(parentWorld).normalize();
    target.set(to[0], to[1], to[2]).normalize();
    aimRotation.setFromUnitVectors(segment, target);
    // world = aim · parentWorld  ⇒  local = parentWorld⁻¹ · aim · parentWorld
    bone.quaternion.copy(parentWorld).invert().multiply(aimRotation).multiply(parentWorld);
    bone.updateMatrixWorld(true);
  }
  root.updateMatrixWorld(true);
  root.position.y += restFloor - lowestFoot(byName);
  root.updateMatrixWorld(true);
}

function lowestFoot(byName) {
  let lowest = Infinity;
  const p = new THREE.Vector3();
  for (const name of ["leftFoot", "rightFoot", "leftToes", "rightToes"]) {
    const bone = byName.get(name);
    if (bone) lowest = Math.min(lowest, bone.getWorldPosition(p).y);
  }
  return Number.isFinite(lowest) ? lowest : 0;
}

/** World positions of every bone (Float32Array xyz), e.g. of a posed skeleton. */
export function boneWorldPositions(skeleton) {
  const out = new Float32Array(3 * skeleton.bones.length);
  const p = new THREE.Vector3();
  skeleton.bones.forEach((bone, b) => {
    bone.updateWorldMatrix(true, false);
    bone.getWorldPosition(p);
    out.set([p.x, p.y, p.z], 3 * b);
  });
  return out;
}

/**
 * The posed body as a plain geometry (positions skinned on the CPU, normals recomputed), for
 * static exports and for baking a pose into a new bind pose.
 */
export function bakePose(skinned) {
  skinned.updateMatrixWorld(true);
  skinned.skeleton.update();
  const source = skinned.geometry;
  const count = source.attributes.position.count;
  const positions = new Float32Array(3 * count);
  const v = new THREE.Vector3();
  for (let i = 0; i < count; i++) {
    skinned.getVertexPosition(i, v); // bone transforms applied, in the mesh's local frame
    positions[3 * i] = v.x;
    positions[3 * i + 1] = v.y;
    positions[3 * i + 2] = v.z;
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(positions, 3));
  geometry.setIndex(source.index.clone());
  geometry.computeVertexNormals();
  return geometry;
}
