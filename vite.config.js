// Vite config for the bodyfit page. The app lives in web/ and builds to dist/ with relative URLs
// (base './'), so dist/ works from any static server and any sub-path. Nothing is fetched from other
// origins: three.js, the wasm module and the shape models are all bundled or emitted next to the page.
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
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

/**
 * Serves and emits the shape models as `models/<name>.bfmodel` beside index.html. They are 3.5 MB
 * of binary data the page fetches at run time (in the worker), so they are plain files at a stable
 * relative URL rather than imported, hashed modules.
 */
function shapeModels() {
  return {
    name: "bodyfit-shape-models",
    configureServer(server) {
      server.middlewares.use((req, res, next) => {
        const match = /\/models\/(\w+)\.bfmodel$/.exec(req.url.split("?")[0]);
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
        const file = modelFile(name);
        if (!fs.existsSync(file)) {
          this.error(`shape model ${file} not found (set BODYFIT_MODEL_DIR to build with others)`);
        }
        this.emitFile({
          type: "asset",
          fileName: `models/${name}.bfmodel`,
          source: fs.readFileSync(file),
        });
      }
    },
  };
}

export default defineConfig({
  root: "web",
  base: "./",
  publicDir: false,
  plugins: [shapeModels()],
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
