// Mesh downloads (GLB, OBJ, STL) through three's own exporters; loaded on first use, so three's
// exporters stay out of the first load. glTF's unit is the metre (glTF 2.0 §3.5), so the GLB is scaled
// from mm; OBJ and STL stay in millimetres, the usual unit of 3D printing and CAD tools.
import * as THREE from "three";
import { GLTFExporter } from "three/addons/exporters/GLTFExporter.js";
import { OBJExporter } from "three/addons/exporters/OBJExporter.js";
import { STLExporter } from "three/addons/exporters/STLExporter.js";
import { bakePose } from "./rig.js";

/**
 * A standalone copy of the body mesh for export (not the one in the scene); a skinned body is
 * exported as posed on screen (its pose baked into the vertices).
 */
function exportMesh(body, scale) {
  const geometry = body.isSkinnedMesh ? bakePose(body) : body.geometry.clone();
  const mesh = new THREE.Mesh(geometry, body.material);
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
