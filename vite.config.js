// Vite config for the bodyfit page. The app lives in web/ and builds to dist/ with relative URLs
// (base './'), so dist/ works from any static server and any sub-path. Nothing is fetched from other
// origins: three.js, the wasm module and the shape models are all bundled or emitted next to the page.
import crypto from "node:crypto";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import zlib from "node:zlib";
import { defineConfig } from "vite";

const kRepoRoot = path.dirname(fileURLToPath(import.meta.url));
// The shipped shape models (data/models/*.bfmodel). BODYFIT_MODEL_DIR points elsewhere, e.g. at
// freshly trained models, without touching data/.
const kModelDir = path.resolve(
  process.env.BODYFIT_MODEL_DIR ?? path.join(kRepoRoot, "data/models"),
);
const kModelNames = ["female", "male"];

function modelFile(name) {
  return path.join(kModelDir, `${name}.bfmodel`);
}

// The content hash in a model's file name: a new model is a new URL, so the old one may be cached
// for ever (tools/serve.mjs, docs/deploying.md).
function contentHash(bytes) {
  return crypto.createHash("sha256").update(bytes).digest("base64url").slice(0, 10);
}

function modelFileName(name) {
  return `models/${name}-${contentHash(fs.readFileSync(modelFile(name)))}.bfmodel`;
}

/**
 * Serves and emits the shape models as `models/<name>-<hash>.bfmodel` beside index.html, and
 * tells the page their names through the module `virtual:bodyfit-models` ({female, male}:
 * paths relative to the page). They are ~1 MB of binary data the page fetches at run time (in
 * the worker), so they are plain files rather than imported modules.
 */
function shapeModels() {
  const virtualId = "virtual:bodyfit-models";
  return {
    name: "bodyfit-shape-models",
    resolveId(id) {
      return id === virtualId ? `\0${virtualId}` : null;
    },
    load(id) {
      if (id !== `\0${virtualId}`) return null;
      const names = {};
      for (const name of kModelNames) {
        if (!fs.existsSync(modelFile(name)))
          this.error(`shape model ${modelFile(name)} not found (set BODYFIT_MODEL_DIR)`);
        names[name] = modelFileName(name);
      }
      return `export default ${JSON.stringify(names)};`;
    },
    configureServer(server) {
      server.middlewares.use((req, res, next) => {
        const match = /\/models\/(\w+)-[\w-]+\.bfmodel$/.exec(req.url.split("?")[0]);
        if (!match || !kModelNames.includes(match[1]) || !fs.existsSync(modelFile(match[1]))) {
          next();
          return;
        }
        res.setHeader("Content-Type", "application/octet-stream");
        fs.createReadStream(modelFile(match[1])).pipe(res);
      });
    },
    generateBundle() {
      for (const name of kModelNames) {
        const source = fs.readFileSync(modelFile(name));
        this.emitFile({ type: "asset", fileName: modelFileName(name), source });
        // Also under its stable name, for pages that embed the size advisor (its model-base
        // folder holds female.bfmodel / male.bfmodel, docs/size-advisor.md): revalidated, not
        // immutable, and not in the service worker's list (the app never fetches it).
        this.emitFile({ type: "asset", fileName: `models/${name}.bfmodel`, source });
      }
    },
  };
}

const kCompressible = /\.(html|js|mjs|css|json|svg|wasm|bfmodel)$/;

/**
 * After the build: a service worker (web/sw.js with the build's file list) and precompressed
 * `.br` and `.gz` copies of every compressible file, for servers that send them as they are.
 */
function offlineAndPrecompressed() {
  let outDir = "";
  return {
    name: "bodyfit-offline-and-precompressed",
    apply: "build",
    configResolved(config) {
      outDir = path.resolve(config.root, config.build.outDir);
    },
    generateBundle(_options, bundle) {
      const stableModels = new Set(kModelNames.map((name) => `models/${name}.bfmodel`));
      const files = Object.keys(bundle).filter((f) => !f.endsWith(".map") && !stableModels.has(f));
      const source = fs
        .readFileSync(path.join(kRepoRoot, "web/sw.js"), "utf8")
        .replace('"__BODYFIT_BUILD_FILES__"', JSON.stringify(files.sort()))
        .replace("__BODYFIT_BUILD_ID__", contentHash(files.join("\n")));
      this.emitFile({ type: "asset", fileName: "sw.js", source });
    },
    writeBundle() {
      const walk = (dir) =>
        fs.readdirSync(dir, { withFileTypes: true }).flatMap((e) => {
          const full = path.join(dir, e.name);
          return e.isDirectory() ? walk(full) : [full];
        });
      for (const file of walk(outDir)) {
        if (!kCompressible.test(file)) continue;
        const bytes = fs.readFileSync(file);
        fs.writeFileSync(`${file}.gz`, zlib.gzipSync(bytes, { level: 9 }));
        fs.writeFileSync(
          `${file}.br`,
          zlib.brotliCompressSync(bytes, {
            params: {
              [zlib.constants.BROTLI_PARAM_QUALITY]: 11,
              [zlib.constants.BROTLI_PARAM_SIZE_HINT]: bytes.length,
            },
          }),
        );
      }
    },
  };
}

export default defineConfig({
  root: "web",
  base: "./",
  publicDir: false,
  plugins: [shapeModels(), offlineAndPrecompressed()],
  build: {
    outDir: "../dist",
    emptyOutDir: true,
    // three.js alone is ~550 kB minified; one app chunk of that size is expected, not a mistake.
    chunkSizeWarningLimit: 800,
    // Keep the .bfm asset and the .wasm as real files (fetched, cached, hashed), never data: URLs.
    assetsInlineLimit: (file) => (/\.(bfm|wasm)$/.test(file) ? false : undefined),
  },
  // The package's worker is a module worker; its chunks must be ES modules too.
  worker: { format: "es" },
  // Emscripten's `new URL('x.wasm', import.meta.url)` must stay next to its module: don't pre-bundle.
  optimizeDeps: { exclude: ["bodyfit"] },
  server: { host: "127.0.0.1" },
  preview: { host: "127.0.0.1" },
});
