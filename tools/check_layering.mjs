// Checks the layering rules (docs/design.md §2) the compiler cannot: the core does no I/O and knows
// nothing of emscripten or the tools; the tools include of the core's internals only its tuning
// (fit/tuning.h); the bindings include only public core headers; the web app uses the wasm
// package by its public entry only. Prints each violation; exits 1 if any.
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

const rules = [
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
