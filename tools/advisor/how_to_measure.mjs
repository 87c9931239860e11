// Writes the advisor's how-to-measure pictures (wasm/src/advisor/how_to_measure.js): for each sex,
// the default body's front silhouette and, for every askable measurement, where bodyfit's own tape
// goes on it (the estimate's explain geometry), projected onto the front view. Girth loops are
// split into the half in front of the body (solid) and behind it (dashed). Deterministic: the
// model's mean-stature, mean-mass body, a fixed grid and fixed rounding.
//
//   node tools/advisor/how_to_measure.mjs [--out FILE] [--check]
//
// --check compares with the committed file instead of writing it (exit 1 when they differ).
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { createBodyfit } from "../../wasm/src/index.js";

const kRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "../..");
const kOut = path.join(kRoot, "wasm/src/advisor/how_to_measure.js");
const kCellMm = 8; // silhouette grid
const kSimplifyMm = 5; // Douglas–Peucker tolerance of the outline
const kMarginMm = 30;
const kStrokeMm = 18;

/** Cells of a grid covered by the projected triangles (front view: x right, y up). */
function rasterize(positions, indices, box) {
  const cols = Math.ceil((box.maxX - box.minX) / kCellMm) + 2;
  const rows = Math.ceil((box.maxY - box.minY) / kCellMm) + 2;
  const filled = new Uint8Array(cols * rows);
  const px = (i) => (positions[3 * i] - box.minX) / kCellMm + 1;
  const py = (i) => (box.maxY - positions[3 * i + 1]) / kCellMm + 1;
  for (let t = 0; t < indices.length; t += 3) {
    const [a, b, c] = [indices[t], indices[t + 1], indices[t + 2]];
    const xs = [px(a), px(b), px(c)];
    const ys = [py(a), py(b), py(c)];
    const area = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (xs[2] - xs[0]) * (ys[1] - ys[0]);
    if (Math.abs(area) < 1e-9) continue;
    for (let y = Math.floor(Math.min(...ys)); y <= Math.ceil(Math.max(...ys)); y++) {
      for (let x = Math.floor(Math.min(...xs)); x <= Math.ceil(Math.max(...xs)); x++) {
        const [cx, cy] = [x + 0.5, y + 0.5];
        const w0 = (xs[1] - cx) * (ys[2] - cy) - (xs[2] - cx) * (ys[1] - cy);
        const w1 = (xs[2] - cx) * (ys[0] - cy) - (xs[0] - cx) * (ys[2] - cy);
        const w2 = (xs[0] - cx) * (ys[1] - cy) - (xs[1] - cx) * (ys[0] - cy);
        const inside = area > 0 ? w0 >= 0 && w1 >= 0 && w2 >= 0 : w0 <= 0 && w1 <= 0 && w2 <= 0;
        if (inside && x >= 0 && y >= 0 && x < cols && y < rows) filled[y * cols + x] = 1;
      }
    }
  }
  return { filled, cols, rows };
}

/** The boundary of the filled cells as closed loops of grid corners. */
function outline({ filled, cols, rows }) {
  const at = (x, y) => x >= 0 && y >= 0 && x < cols && y < rows && filled[y * cols + x] === 1;
  const next = new Map(); // "x,y" → [x, y] of the following corner (filled on the right)
  const add = (x0, y0, x1, y1) => next.set(`${x0},${y0}`, [x1, y1]);
  for (let y = 0; y < rows; y++)
    for (let x = 0; x < cols; x++) {
      if (!at(x, y)) continue;
      if (!at(x, y - 1)) add(x, y, x + 1, y);
      if (!at(x + 1, y)) add(x + 1, y, x + 1, y + 1);
      if (!at(x, y + 1)) add(x + 1, y + 1, x, y + 1);
      if (!at(x - 1, y)) add(x, y + 1, x, y);
    }
  const loops = [];
  for (const start of [...next.keys()].sort()) {
    if (!next.has(start)) continue;
    const loop = [];
    let key = start;
    while (next.has(key)) {
      const [x, y] = key.split(",").map(Number);
      loop.push([x, y]);
      const to = next.get(key);
      next.delete(key);
      key = `${to[0]},${to[1]}`;
    }
    if (loop.length >= 4) loops.push(loop);
  }
  return loops;
}

function simplify(points, tolerance) {
  if (points.length < 3) return points;
  const [a, b] = [points[0], points[points.length - 1]];
  let worst = 0;
  let index = 0;
  const len = Math.hypot(b[0] - a[0], b[1] - a[1]) || 1;
  for (let i = 1; i < points.length - 1; i++) {
    const p = points[i];
    const d = Math.abs((b[0] - a[0]) * (a[1] - p[1]) - (a[0] - p[0]) * (b[1] - a[1])) / len;
    if (d > worst) [worst, index] = [d, i];
  }
  if (worst <= tolerance) return [a, b];
  return [
    ...simplify(points.slice(0, index + 1), tolerance).slice(0, -1),
    ...simplify(points.slice(index), tolerance),
  ];
}

function silhouettePath(body, box) {
  const grid = rasterize(body.positions, body.indices, box);
  const toMm = ([x, y]) => [box.minX + (x - 1) * kCellMm, -(box.maxY - (y - 1) * kCellMm)];
  return outline(grid)
    .map((loop) => {
      const mm = loop.map(toMm);
      // Split the closed loop in two halves so the simplification keeps both ends.
      const half = Math.floor(mm.length / 2);
      const pts = [
        ...simplify(mm.slice(0, half + 1), kSimplifyMm).slice(0, -1),
        ...simplify([...mm.slice(half), mm[0]], kSimplifyMm).slice(0, -1),
      ];
      return `M${pts.map(([x, y]) => `${Math.round(x)} ${Math.round(y)}`).join("L")}Z`;
    })
    .join("");
}

/** A tape's front and back halves as SVG path data (front view, y up → SVG y down). */
function tapePaths(e) {
  const pts = [];
  for (let i = 0; i < e.points.length; i += 3)
    pts.push([e.points[i], -e.points[i + 1], e.points[i + 2]]);
  if (e.closed) pts.push(pts[0]);
  const zMean = pts.reduce((s, p) => s + p[2], 0) / pts.length;
  const runs = { front: "", back: "" };
  let last = null;
  for (let i = 0; i + 1 < pts.length; i++) {
    const [p, q] = [pts[i], pts[i + 1]];
    const side = !e.closed || (p[2] + q[2]) / 2 >= zMean ? "front" : "back";
    const xy = (r) => `${Math.round(r[0])} ${Math.round(r[1])}`;
    if (last !== side) runs[side] += `M${xy(p)}`;
    runs[side] += `L${xy(q)}`;
    last = side;
  }
  return runs;
}

async function pictures() {
  const bodyfit = await createBodyfit();
  const out = {};
  for (const sex of ["female", "male"]) {
    const model = await bodyfit.loadModel(path.join(kRoot, `data/models/${sex}.bfmodel`));
    const sizing = model.sizing();
    const mean = (name) => model.measurements.find((m) => m.name === name).populationMean;
    const body = model.estimate(
      { stature: mean("stature"), body_mass: mean("body_mass") },
      { stages: "linear", explain: true },
    );
    const box = { minX: Infinity, maxX: -Infinity, minY: Infinity, maxY: -Infinity };
    for (let i = 0; i < body.positions.length; i += 3) {
      box.minX = Math.min(box.minX, body.positions[i]);
      box.maxX = Math.max(box.maxX, body.positions[i]);
      box.minY = Math.min(box.minY, body.positions[i + 1]);
      box.maxY = Math.max(box.maxY, body.positions[i + 1]);
    }
    const tapes = {};
    for (const m of sizing.measurements.filter((x) => x.askable))
      if (body.explain[m.name]) tapes[m.name] = tapePaths(body.explain[m.name]);
    const [x0, y0] = [Math.round(box.minX - kMarginMm), Math.round(-box.maxY - kMarginMm)];
    const [w, h] = [
      Math.round(box.maxX - box.minX + 2 * kMarginMm),
      Math.round(box.maxY - box.minY + 2 * kMarginMm),
    ];
    out[sex] = {
      viewBox: `${x0} ${y0} ${w} ${h}`,
      stroke: kStrokeMm,
      silhouette: silhouettePath(body, box),
      tapes,
    };
    sizing.dispose();
    model.dispose();
  }
  return out;
}

const text =
  "// Generated by tools/advisor/how_to_measure.mjs from the default models' explain geometry;\n" +
  "// do not edit. Per sex: the mean body's front silhouette and each askable tape (mm, SVG y down).\n" +
  `export const kPictures = ${JSON.stringify(await pictures())};\n`;
const args = process.argv.slice(2);
const outIndex = args.indexOf("--out");
const out = outIndex >= 0 ? path.resolve(args[outIndex + 1]) : kOut;
if (args.includes("--check")) {
  const same = fs.existsSync(out) && fs.readFileSync(out, "utf8") === text;
  console.log(
    same ? "how_to_measure.js: up to date" : "how_to_measure.js: differs from the tool's output",
  );
  process.exit(same ? 0 : 1);
}
fs.writeFileSync(out, text);
console.log(`wrote ${path.relative(kRoot, out)} (${text.length} bytes)`);
