// Checks the layering rules (docs/design.md §2) the compiler cannot: the core does no I/O and knows
// nothing of emscripten or the tools; inside the core, geometry knows no body anatomy and the
// measurement layer nothing of models, fitting or the build-only code, and the runtime nothing of
// the build-only code (core/offline); the tools include of the core's internals only its tuning
// (fit/tuning.h) and its header-only helpers (util/); the bindings include only public core
// headers; the web app uses the wasm package by its public entry only. Prints each violation;
// exits 1 if any.
import { readFileSync, readdirSync, statSync } from "node:fs";
import { join, relative } from "node:path";

const root = new URL("..", import.meta.url).pathname;

function files(dir, pattern) {
  const out = [];
  for (const name of readdirSync(join(root, dir))) {
    const path = join(dir, name);
    if (statSync(join(root, path)).isDirectory()) {
      if (name !== "generated" && name !== "dist") out.push(...files(path, pattern));
    } else if (pattern.test(name)) out.push(path);
  }
  return out;
}

// The public headers of each core layer (core/include/bodyfit/), and the build-only ones
// (core/offline/include/bodyfit/).
const geometryHeaders = ["halfedge", "mesh", "mesh_codec", "self_intersection", "shortest_path"];
const measureHeaders = ["measure"];
const offlineHeaders = ["body_basis", "body_jacobian", "train"];
const publicHeaders = (names) => names.map((n) => `core/include/bodyfit/${n}.h`);
const includeOf = (names) => `"bodyfit/(?:${names.join("|")})\\.h"`;
const allCoreHeaders = readdirSync(join(root, "core/include/bodyfit")).map((n) => n.slice(0, -2));

const rules = [
  {
    where: [...files("core/src/geometry", /\.(h|cpp)$/), ...publicHeaders(geometryHeaders)],
    forbid: new RegExp(
      `#include\\s*(?!${includeOf(geometryHeaders)}|"bodyfit/status\\.h"|"(?:geometry|io|util)/)"` +
        `|\\b(?:Landmark|MeasurementSet|MeasurementDefinition|landmarkPoint)\\b`,
    ),
    why: "geometry includes only geometry (and status, io, util) headers and knows no body anatomy",
  },
  {
    where: [...files("core/src/measure", /\.(h|cpp)$/), ...publicHeaders(measureHeaders)],
    forbid: new RegExp(
      `#include\\s*"(?:bodyfit/(?:${allCoreHeaders
        .filter(
          (n) => !geometryHeaders.includes(n) && !measureHeaders.includes(n) && n !== "status",
        )
        .concat(offlineHeaders)
        .join("|")})\\.h|(?:fit|model)/)`,
    ),
    why: "the measurement layer includes neither the model, fit nor build-only layers",
  },
  {
    where: [
      ...files("core/src", /\.(h|cpp)$/),
      ...files("core/include", /\.h$/),
      "wasm/bindings.cpp",
    ],
    forbid: new RegExp(`#include\\s*${includeOf(offlineHeaders)}`),
    why: "the runtime (core/src, core/include, the bindings) includes no build-only header",
  },
  {
    where: files("core", /\.(h|cpp)$/),
    forbid:
      /#include\s*[<"](emscripten\/.*|fstream|iostream|filesystem|io\/file_io\.h|io\/obj_io\.h|makehuman\/.*)[>"]/,
    why: "the core does no I/O and includes neither emscripten nor tools headers",
  },
  {
    where: files("tools", /\.(h|cpp)$/),
    forbid: /#include\s*"(fit\/(?!tuning\.h")|geometry\/|measure\/|body\/|model\/|io\/byte_io\.h)/,
    why: "tools include the core's public headers, and of its internals only fit/tuning.h",
  },
  {
    where: ["wasm/bindings.cpp", "wasm/sizing_bindings.cpp"],
    forbid: /#include\s*"(?!bodyfit\/)[^"]*"/,
    why: "the bindings include only public core headers (bodyfit/...)",
  },
  {
    where: files("web", /\.(js|mjs|ts|html)$/),
    forbid: /from\s+['"](\.\.\/)+wasm\/|from\s+['"]bodyfit\/(?!package\.json)/,
    why: "the web app imports the wasm package by its public entry 'bodyfit' only",
  },
];

let violations = 0;
for (const { where, forbid, why } of rules) {
  for (const file of where) {
    readFileSync(join(root, file), "utf8")
      .split("\n")
      .forEach((line, i) => {
        if (forbid.test(line)) {
          console.error(`${relative(root, join(root, file))}:${i + 1}: ${line.trim()}  (${why})`);
          violations++;
        }
      });
  }
}
if (violations) process.exit(1);
console.log("    layering: ok");
