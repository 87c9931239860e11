// The wasm module's speed next to the native core, and its size (issue #6 goals: full ≤ 50 ms in
// wasm, wasm / native ≤ 1.5, wasm ≤ 300 KB gzip). Run: node bench/wasm_bench.mjs (or ./dev bench).
//   BODYFIT_MODEL=path   the model (default data/models/female.bfmodel)
//   BENCH_REPS=n         timed estimates per case and stage (default 25, after 5 warm-up runs)
//   BENCH_NATIVE=0       skip the native side (it runs build/bin/bodyfit estimate per input)
//   BODYFIT_SIZING=path  the sizing model of the size recommendation (data/sizing/female.json)
//   BODYFIT_CHART=path   its size chart (data/size-charts/womens-tops.json)
// Times are medians, wall clock unless marked cpu. "core" is the sum of the estimate's own stage
// timings (linear, pca, full, measure) on both sides, so the ratio compares the same work; the
// native side is one estimate per CLI process (its report's timings), so it includes first-touch
// costs a warm wasm loop does not have. "call" is the whole JS call in wasm (reconstruction,
// conversions, normals and, with +explain, the explain pass); "call cpu" is its process CPU time,
// steadier than wall time on a shared machine.
import { execFileSync } from "node:child_process";
import { existsSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { loadavg, tmpdir } from "node:os";
import { join } from "node:path";
import { gzipSync } from "node:zlib";

import { createBodyfit } from "bodyfit";

const root = new URL("..", import.meta.url).pathname;
const modelPath = process.env.BODYFIT_MODEL ?? join(root, "data/models/female.bfmodel");
const reps = Number(process.env.BENCH_REPS ?? 25);
const cli = join(root, "build/bin/bodyfit");
const wasmPath = join(root, "wasm/dist/bodyfit_core.wasm");

const cases = {
  "stature+waist": { stature: 1700, waist_circumference: 820 },
  "5 measurements": {
    stature: 1650,
    chest_circumference: 900,
    waist_circumference: 760,
    hip_circumference: 1000,
    body_mass: 62,
  },
  "10 measurements": {
    stature: 1720,
    crotch_height: 800,
    arm_length: 600,
    shoulder_breadth: 390,
    neck_circumference: 340,
    chest_circumference: 960,
    waist_circumference: 820,
    hip_circumference: 1040,
    thigh_circumference: 600,
    body_mass: 70,
  },
};

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};
const coreMs = (t) => t.linear + t.pca + t.full + t.measure;
const fmt = (x) => (x === undefined ? "-" : x.toFixed(2));

if (!existsSync(modelPath)) {
  console.error(`no model at ${modelPath} (set BODYFIT_MODEL)`);
  process.exit(1);
}
const bodyfit = await createBodyfit();
const model = await bodyfit.loadModel(modelPath);

// V8 runs new wasm code in its baseline compiler and optimises it in the background: time only
// after a few seconds of work, as a page does after its first estimates.
const warmStart = performance.now();
while (performance.now() - warmStart < 3000)
  for (const m of Object.values(cases)) model.estimate(m, { stages: "full" });

function wasmRun(measurements, stages, explain) {
  for (let i = 0; i < 3; i++) model.estimate(measurements, { stages, explain });
  const core = [];
  const call = [];
  const cpu = [];
  for (let i = 0; i < reps; i++) {
    const before = process.cpuUsage();
    const r = model.estimate(measurements, { stages, explain });
    const used = process.cpuUsage(before);
    core.push(coreMs(r.timings));
    call.push(r.timings.total);
    cpu.push((used.user + used.system) / 1000);
  }
  return { core: median(core), call: median(call), cpu: median(cpu) };
}

function nativeRun(measurements, stages) {
  if (process.env.BENCH_NATIVE === "0" || !existsSync(cli)) return undefined;
  const dir = mkdtempSync(join(tmpdir(), "bodyfit-bench-"));
  try {
    writeFileSync(join(dir, "in.json"), JSON.stringify(measurements));
    const times = [];
    const n = Math.max(5, Math.ceil(reps / 2));
    for (let i = 0; i < n; i++) {
      execFileSync(
        cli,
        [
          "estimate",
          ...["--model", modelPath, "--measurements", join(dir, "in.json")],
          ...["--out", join(dir, "body.obj"), "--report", join(dir, "r.json"), "--stages", stages],
        ],
        { stdio: "ignore" },
      );
      const t = JSON.parse(readFileSync(join(dir, "r.json"), "utf8")).timings_ms;
      times.push(t.linear + t.pca + t.full + t.measure);
    }
    return median(times);
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
}

const wasm = readFileSync(wasmPath);
console.log(`model ${modelPath}, ${model.vertexCount} vertices, ${model.components} components`);
console.log(
  `load average ${loadavg()
    .map((x) => x.toFixed(1))
    .join(" ")} (busy machines give noisy times)`,
);
console.log(
  `wasm size: ${(wasm.length / 1024).toFixed(1)} KB raw, ${(gzipSync(wasm, { level: 9 }).length / 1024).toFixed(1)} KB gzip (-9); ` +
    `bodyfit_core.mjs ${(readFileSync(wasmPath.replace(/\.wasm$/, ".mjs")).length / 1024).toFixed(1)} KB`,
);
// Loading a model file in wasm: parse, checksums, the codecs' decode and the mesh prediction's
// inverse (issue 18's goal: ≤ 50 ms), and the preview a prefix holds.
{
  const bytes = new Uint8Array(readFileSync(modelPath));
  const times = [];
  for (let i = 0; i < 9; i++) {
    const t0 = performance.now();
    bodyfit.loadModelBytes(bytes).dispose();
    times.push(performance.now() - t0);
  }
  const half = bytes.subarray(0, Math.floor(bytes.length * 0.7));
  const prefixTimes = [];
  let components = 0;
  for (let i = 0; i < 9; i++) {
    const t0 = performance.now();
    const prefix = bodyfit.loadModelPrefix(half);
    prefixTimes.push(performance.now() - t0);
    components = prefix?.model.components ?? 0;
    prefix?.model.dispose();
  }
  console.log(
    `model load in wasm (${bytes.length} B, ${(gzipSync(bytes, { level: 9 }).length / 1024).toFixed(1)} KB gzip): ` +
      `median ${median(times).toFixed(1)} ms of 9; its first 70 % as a prefix (${components} components) ` +
      `${median(prefixTimes).toFixed(1)} ms`,
  );
}
console.log(`medians of ${reps} (native: of ${Math.max(5, Math.ceil(reps / 2))} CLI runs), ms`);
console.log(
  [
    "case".padEnd(16),
    "stages",
    "wasm core",
    "wasm call",
    "call cpu",
    "+explain",
    "native core",
    "ratio (core)",
  ].join("\t"),
);
const ratios = { linear: [], full: [] };
for (const [name, measurements] of Object.entries(cases)) {
  for (const stages of ["linear", "full"]) {
    const plain = wasmRun(measurements, stages, false);
    const explained = wasmRun(measurements, stages, true);
    const native = nativeRun(measurements, stages);
    const ratio = native ? plain.core / native : undefined;
    if (ratio) ratios[stages].push(ratio);
    console.log(
      [
        name.padEnd(16),
        stages,
        fmt(plain.core),
        fmt(plain.call),
        fmt(plain.cpu),
        fmt(explained.call),
        fmt(native),
        ratio ? ratio.toFixed(2) : "-",
      ].join("\t"),
    );
  }
}
for (const stages of ["linear", "full"])
  if (ratios[stages].length)
    console.log(`median wasm/native ratio, ${stages}: ${median(ratios[stages]).toFixed(2)}`);

// One size recommendation from a loaded sizing model (issue 15 goal: ≤ 1 ms), with and without
// ask-next (which looks ahead over every askable measurement not entered): the shipped sizing file
// and women's tops chart unless BODYFIT_SIZING / BODYFIT_CHART name others.
const sizingPath = process.env.BODYFIT_SIZING ?? join(root, "data/sizing/female.json");
const chartPath = process.env.BODYFIT_CHART ?? join(root, "data/size-charts/womens-tops.json");
const sizing = await bodyfit.loadSizing(sizingPath);
const chart = sizing.parseChart(readFileSync(chartPath, "utf8"));
const sizingCases = {
  "stature+mass": { stature: 1650, body_mass: 62 },
  "+ chest": { stature: 1650, body_mass: 62, chest_circumference: 910 },
};
const sizingReps = Math.max(100, reps * 4);
console.log(
  `size recommendation: ${chartPath} (${chart.info.sizes.length} sizes, ${chart.info.dimensions.length} dimensions), medians of ${sizingReps}, ms`,
);
console.log(["case".padEnd(16), "askNext", "wasm call", "call cpu"].join("\t"));
for (const [name, measurements] of Object.entries(sizingCases))
  for (const askNext of [false, true]) {
    const warm = performance.now();
    while (performance.now() - warm < 500) sizing.recommend(chart, measurements, { askNext });
    const call = [];
    const cpu = [];
    for (let i = 0; i < sizingReps; i++) {
      const before = process.cpuUsage();
      const start = performance.now();
      sizing.recommend(chart, measurements, { askNext });
      call.push(performance.now() - start);
      const used = process.cpuUsage(before);
      cpu.push((used.user + used.system) / 1000);
    }
    console.log(
      [name.padEnd(16), String(askNext), median(call).toFixed(3), median(cpu).toFixed(3)].join(
        "\t",
      ),
    );
  }
chart.dispose();
sizing.dispose();
model.dispose();

// The native estimate benchmark (issue 5), when this build has it: warm, in one process.
const nativeBench = join(root, "build/bin/bodyfit_bench");
if (process.env.BENCH_NATIVE !== "0" && existsSync(nativeBench)) {
  const list = execFileSync(nativeBench, ["--benchmark_list_tests"], { encoding: "utf8" });
  if (/Estimat/.test(list)) {
    // Google Benchmark writes the CV of an all-zero counter as a bare NaN, which is not JSON.
    const json = JSON.parse(
      execFileSync(
        nativeBench,
        [
          "--benchmark_filter=Estimat",
          "--benchmark_repetitions=5",
          "--benchmark_report_aggregates_only=true",
          "--benchmark_format=json",
        ],
        { encoding: "utf8", env: { ...process.env, BODYFIT_MODEL_DIR: join(modelPath, "..") } },
      ).replace(/\bNaN\b/g, "null"),
    );
    console.log("native bodyfit_bench (warm, its own inputs), medians:");
    for (const b of json.benchmarks.filter((b) => b.aggregate_name === "median"))
      console.log(
        `  ${b.run_name}: ${(b.real_time / (b.time_unit === "us" ? 1e3 : b.time_unit === "ns" ? 1e6 : 1)).toFixed(2)} ms`,
      );
  }
}
