// The floor of bench/first_body.mjs: the page's own viewer (web/viewer.js: renderer, lights,
// camera, material) drawing the same mean body from a plain mesh file (mesh.bin: vertex count,
// triangle count, float32 positions and normals, uint32 indices), with no wasm, no model and no
// estimate. What any page drawing this body with three.js pays: the time to beat.
import { Viewer } from "../../web/viewer.js";

const marks = {};
const mark = (name) => (marks[name] = Math.round(performance.now()));
const nextFrame = () => new Promise((resolve) => requestAnimationFrame(() => resolve()));

const meshBytes = fetch("./mesh.bin").then((r) => r.arrayBuffer());
const viewer = new Viewer(document.getElementById("viewport"));
mark("viewer");
const buffer = await meshBytes;
mark("mesh");
const [v, t] = new Uint32Array(buffer, 0, 2);
const positions = new Float32Array(buffer, 8, 3 * v);
const normals = new Float32Array(buffer, 8 + 12 * v, 3 * v);
const indices = new Uint32Array(buffer, 8 + 24 * v, 3 * t);
viewer.setBody({ positions, normals, indices });
mark("shown");
await nextFrame();
await nextFrame();
mark("painted");
window.__bodyfit = { marks, firstBodyMs: marks.painted };
