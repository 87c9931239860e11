// Rigged exports (docs/rigging.md): a skinned GLB in the rest pose, and a VRM 1.0 avatar baked
// to VRM's T-pose. Both through three's GLTFExporter, in metres in the vertex and bone positions
// (no node scaling), with the skinned mesh and the root bone at the scene root (the layout the
// Khronos validator accepts without warnings), JOINTS_0 u8 and WEIGHTS_0 normalised u16 whose
// integers sum to 65535 (exactly 1). three-vrm has no exporter: a GLTFExporter plugin adds the
// VRMC_vrm extension (humanoid bone map and meta) after the glTF is written.
import * as THREE from "three";
import { GLTFExporter } from "three/addons/exporters/GLTFExporter.js";
import { applyPose, bakePose, boneWorldPositions, buildSkeleton, skinnedBody } from "./rig.js";

const kMmToM = 0.001;

/** VRM 1.0 meta fields the export dialog offers, with their allowed values (VRMC_vrm meta). */
export const kVrmUsageFields = {
  avatarPermission: ["onlyAuthor", "onlySeparatelyLicensedPerson", "everyone"],
  commercialUsage: ["personalNonProfit", "personalProfit", "corporation"],
  creditNotation: ["required", "unnecessary"],
  modification: ["prohibited", "allowModification", "allowModificationRedistribution"],
  allowRedistribution: [false, true],
  allowExcessivelyViolentUsage: [false, true],
  allowExcessivelySexualUsage: [false, true],
  allowPoliticalOrReligiousUsage: [false, true],
  allowAntisocialOrHateUsage: [false, true],
};

export const kThirdPartyLicenses =
  "Body shape, skeleton and skin weights derived from MakeHuman's base mesh, targets and default " +
  "rig (makehumancommunity/makehuman), released under CC0 1.0 " +
  "(https://creativecommons.org/publicdomain/zero/1.0/). Made with bodyfit.";

/**
 * The skinned body ready for the exporter: a scene holding the SkinnedMesh and its root bone,
 * positions and joints in metres. `positions` / `joints` in mm, `rig` as Model.rig.
 */
function exportScene({ positions, indices }, rig, joints, { name = "bodyfit body" } = {}) {
  const geometry = new THREE.BufferGeometry();
  const metres = new Float32Array(positions.length);
  for (let i = 0; i < positions.length; i++) metres[i] = positions[i] * kMmToM;
  geometry.setAttribute("position", new THREE.BufferAttribute(metres, 3));
  geometry.setIndex(new THREE.BufferAttribute(Uint32Array.from(indices), 1));
  geometry.computeVertexNormals();
  geometry.setAttribute("skinIndex", new THREE.Uint8BufferAttribute(rig.skinJoints.slice(), 4));
  const weights = new Uint16Array(rig.skinWeights.length);
  for (let i = 0; i < weights.length; i++) weights[i] = rig.skinWeights[i] * 257; // 255 → 65535
  geometry.setAttribute("skinWeight", new THREE.Uint16BufferAttribute(weights, 4, true));
  const material = new THREE.MeshStandardMaterial({ color: 0xd9a98c, roughness: 0.65 });
  material.name = "skin";
  const mesh = new THREE.SkinnedMesh(geometry, material);
  mesh.name = name;
  const { skeleton, root } = buildSkeleton(rig, joints, kMmToM);
  const scene = new THREE.Scene();
  scene.add(mesh, root);
  scene.updateMatrixWorld(true);
  mesh.bind(skeleton, new THREE.Matrix4());
  return { scene, mesh, skeleton, geometry, material };
}

async function writeGlb(scene, plugins = []) {
  const exporter = new GLTFExporter();
  for (const plugin of plugins) exporter.register(plugin);
  return exporter.parseAsync(scene, { binary: true, onlyVisible: false });
}

/** A rigged GLB (ArrayBuffer) of a body in its rest (bind) pose. */
export async function exportRiggedGlb(body, rig, joints) {
  const { scene, geometry, material } = exportScene(body, rig, joints);
  try {
    return await writeGlb(scene);
  } finally {
    geometry.dispose();
    material.dispose();
  }
}

/**
 * The body re-posed to VRM's T-pose and baked: positions and joints (mm) of the T-posed body,
 * moved so its lowest vertex is on y = 0.
 */
export function tPosedBody(body, rig, joints) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute(
    "position",
    new THREE.BufferAttribute(Float32Array.from(body.positions), 3),
  );
  geometry.setIndex(new THREE.BufferAttribute(Uint32Array.from(body.indices), 1));
  const material = new THREE.MeshBasicMaterial();
  const skinned = skinnedBody(geometry, material, rig, joints);
  applyPose(skinned.skeleton, "tpose");
  const baked = bakePose(skinned);
  const positions = baked.attributes.position.array;
  const posedJoints = boneWorldPositions(skinned.skeleton);
  let floor = Infinity;
  for (let i = 1; i < positions.length; i += 3) floor = Math.min(floor, positions[i]);
  for (let i = 1; i < positions.length; i += 3) positions[i] -= floor;
  for (let i = 1; i < posedJoints.length; i += 3) posedJoints[i] -= floor;
  baked.dispose();
  geometry.dispose();
  material.dispose();
  return { positions, indices: body.indices, joints: posedJoints };
}

/** Checks `meta` (the export dialog's answers) and fills VRM 1.0's required fields. */
export function vrmMeta(meta = {}) {
  const name = String(meta.name ?? "").trim() || "bodyfit avatar";
  const authors = (Array.isArray(meta.authors) ? meta.authors : [meta.authors ?? ""])
    .map((a) => String(a).trim())
    .filter(Boolean);
  const out = {
    name,
    version: "1",
    authors: authors.length ? authors : ["bodyfit user"],
    licenseUrl: "https://vrm.dev/licenses/1.0/",
    thirdPartyLicenses: kThirdPartyLicenses,
  };
  for (const [field, allowed] of Object.entries(kVrmUsageFields)) {
    const value = meta[field] ?? allowed[0];
    if (!allowed.includes(value))
      throw new RangeError(`VRM meta ${field} must be one of ${allowed.join(", ")}; got ${value}`);
    out[field] = value;
  }
  return out;
}

// GLTFExporter plugin: the VRMC_vrm extension, with every rig bone in the humanoid map (the rig's
// bone names are VRM's humanoid bone names).
class VrmExtension {
  constructor(writer, skeleton, meta) {
    this.writer = writer;
    this.name = "VRMC_vrm";
    this.skeleton = skeleton;
    this.meta = meta;
  }

  afterParse() {
    const json = this.writer.json;
    const humanBones = {};
    for (const bone of this.skeleton.bones)
      humanBones[bone.name] = { node: this.writer.nodeMap.get(bone) };
    json.extensionsUsed = [...new Set([...(json.extensionsUsed ?? []), "VRMC_vrm"])];
    json.extensions = json.extensions ?? {};
    json.extensions.VRMC_vrm = {
      specVersion: "1.0",
      meta: this.meta,
      humanoid: { humanBones },
    };
  }
}

/** A VRM 1.0 avatar (ArrayBuffer): the body baked to the T-pose, `meta` as vrmMeta takes it. */
export async function exportVrm(body, rig, joints, meta) {
  const vrm = vrmMeta(meta);
  const posed = tPosedBody(body, rig, joints);
  const { scene, skeleton, geometry, material } = exportScene(posed, rig, posed.joints, {
    name: vrm.name,
  });
  try {
    return await writeGlb(scene, [(writer) => new VrmExtension(writer, skeleton, vrm)]);
  } finally {
    geometry.dispose();
    material.dispose();
  }
}
