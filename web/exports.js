// Downloads (GLB, OBJ, STL, measurements JSON) and the measurements JSON import. The meshes go
// through three's own exporters. glTF's unit is the metre (glTF 2.0 §3.5), so the GLB is scaled
// from mm; OBJ and STL stay in millimetres, the usual unit of 3D printing and CAD tools.
import * as THREE from "three";
import { GLTFExporter } from "three/addons/exporters/GLTFExporter.js";
import { OBJExporter } from "three/addons/exporters/OBJExporter.js";
import { STLExporter } from "three/addons/exporters/STLExporter.js";

export const kMeasurementsFormat = "bodyfit measurements";

/** A standalone copy of the body mesh for export (not the one in the scene). */
function exportMesh(body, scale) {
  const mesh = new THREE.Mesh(body.geometry.clone(), body.material);
  mesh.name = "bodyfit body";
  mesh.scale.setScalar(scale);
  mesh.updateMatrixWorld(true);
  return mesh;
}

export async function exportGlb(body) {
  const mesh = exportMesh(body, 0.001);
  try {
    const glb = await new GLTFExporter().parseAsync(mesh, { binary: true });
    return new Blob([glb], { type: "model/gltf-binary" });
  } finally {
    mesh.geometry.dispose();
  }
}

export function exportObj(body) {
  const mesh = exportMesh(body, 1);
  try {
    const header = "# bodyfit body, millimetres, y up, feet on y = 0\n";
    return new Blob([header + new OBJExporter().parse(mesh)], { type: "text/plain" });
  } finally {
    mesh.geometry.dispose();
  }
}

export function exportStl(body) {
  const mesh = exportMesh(body, 1);
  try {
    const stl = new STLExporter().parse(mesh, { binary: true });
    return new Blob([stl], { type: "model/stl" });
  } finally {
    mesh.geometry.dispose();
  }
}

/** The measurements file: what was asked (model units), what the body has, what was predicted. */
export function measurementsJson({ sex, requested, achieved, predicted }) {
  const doc = {
    format: kMeasurementsFormat,
    version: 1,
    units: { length: "mm", body_mass: "kg" },
    sex,
    measurements: requested,
    achieved,
    predicted,
  };
  return new Blob([`${JSON.stringify(doc, null, 2)}\n`], { type: "application/json" });
}

/**
 * Reads a measurements JSON: the file above, or a plain {name: value} object (mm, kg). Returns
 * {sex?, measurements}; throws an Error with a message for people when it is not one.
 */
export function parseMeasurementsJson(text) {
  let doc;
  try {
    doc = JSON.parse(text);
  } catch {
    throw new Error("the file is not JSON");
  }
  if (doc === null || typeof doc !== "object" || Array.isArray(doc)) {
    throw new Error("the file does not hold an object of measurements");
  }
  const isOurs = doc.format === kMeasurementsFormat;
  const measurements = isOurs ? doc.measurements : doc;
  if (measurements === null || typeof measurements !== "object" || Array.isArray(measurements)) {
    throw new Error('"measurements" is not an object');
  }
  const values = {};
  for (const [name, value] of Object.entries(measurements)) {
    if (typeof value !== "number" || !Number.isFinite(value)) {
      throw new Error(`${name} is not a number`);
    }
    values[name] = value;
  }
  const sex = isOurs && (doc.sex === "female" || doc.sex === "male") ? doc.sex : undefined;
  return { sex, measurements: values };
}

/** Saves a Blob as a file through a temporary link (no server round trip). */
export function download(blob, fileName) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement("a");
  link.href = url;
  link.download = fileName;
  document.body.append(link);
  link.click();
  link.remove();
  // The download has started by the next task; revoking later would only keep memory alive.
  setTimeout(() => URL.revokeObjectURL(url), 0);
}
