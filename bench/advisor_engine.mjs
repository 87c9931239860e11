// The size advisor's engine call in node: one recommendation from the sizing-only module
// (wasm/dist/bodyfit_sizing.wasm, what the advisor fetches) against the full module, with and
// without ask-next, as a page makes it — the first call in a fresh process (lazy wasm compilation,
// the fixed draws made once, code not yet tiered up), the second, and the median of later calls.
// wasm_bench.mjs times only warmed-up calls; the advisor's shopper gets the first one.
// Each figure is the median over --runs fresh processes (default 5). `cmake --build build-wasm`
// first.
//   node bench/advisor_engine.mjs [--runs N]
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";

const kRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");
const kDist = path.join(kRoot, "wasm/dist");
const kLater = 40;

function median(xs) {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
}

/** One fresh process's timings (ms) for one module and one ask-next setting. */
async function child(moduleName, askNext) {
  const { loadSizingJson } = await import("../wasm/src/sizing.js");
  let raw;
  if (moduleName === "sizing-only") {
    const { default: create } = await import("../wasm/dist/bodyfit_sizing.mjs");
    raw = await create({ wasmBinary: fs.readFileSync(path.join(kDist, "bodyfit_sizing.wasm")) });
  }
  const text = fs.readFileSync(path.join(kDist, "sizing/female.json"), "utf8");
  const chartText = fs.readFileSync(path.join(kRoot, "data/size-charts/womens-tops.json"), "utf8");
  let sizing;
  if (raw) sizing = loadSizingJson(raw, text);
  else {
    const { createBodyfit } = await import("../wasm/src/index.js");
    sizing = (await createBodyfit()).loadSizingJson(text);
  }
  const chart = sizing.parseChart(chartText);
  const entered = { stature: 1650, body_mass: 60 };
  const times = [];
  for (let i = 0; i < 2 + kLater; i++) {
    const t = performance.now();
    sizing.recommend(chart, entered, { fit: "regular", askNext });
    times.push(performance.now() - t);
  }
  return { first: times[0], second: times[1], later: median(times.slice(2)) };
}

if (process.argv[2] === "--child") {
  const out = await child(process.argv[3], process.argv[4] === "ask");
  process.stdout.write(JSON.stringify(out));
} else {
  const runs = Number(process.argv[process.argv.indexOf("--runs") + 1]) || 5;
  const wasm = fs.statSync(path.join(kDist, "bodyfit_sizing.wasm")).size;
  console.log(
    `advisor engine call (female sizing, womens-tops chart, 165 cm / 60 kg), medians of ${runs} fresh processes, ms; bodyfit_sizing.wasm ${(wasm / 1024).toFixed(0)} KB raw`,
  );
  console.log("module        ask-next  first call  second call  later calls");
  for (const moduleName of ["sizing-only", "full"])
    for (const ask of ["ask", "no-ask"]) {
      const rows = [];
      for (let r = 0; r < runs; r++)
        rows.push(
          JSON.parse(
            execFileSync(
              process.execPath,
              [fileURLToPath(import.meta.url), "--child", moduleName, ask],
              {
                encoding: "utf8",
              },
            ),
          ),
        );
      const m = (k) =>
        median(rows.map((x) => x[k]))
          .toFixed(2)
          .padStart(10);
      console.log(
        `${moduleName.padEnd(13)} ${(ask === "ask" ? "yes" : "no").padEnd(8)} ${m("first")}  ${m("second")}   ${m("later")}`,
      );
    }
}
