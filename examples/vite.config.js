// The example shop (examples/shop.html), built into dist/examples/ after the app (npm run build).
// It embeds the size advisor as a third party would — one import of `bodyfit/size-advisor`, one
// tag per product — and ships two of the repository's size charts beside it; the mesh models the
// "See my body" view loads are the app's (dist/models/, hence model-base="../models/").
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { defineConfig } from "vite";

const kRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");
const kCharts = ["womens-tops", "mens-trousers"];

function sizeCharts() {
  const file = (name) => path.join(kRoot, "data/size-charts", `${name}.json`);
  return {
    name: "bodyfit-example-charts",
    configureServer(server) {
      server.middlewares.use((req, res, next) => {
        const match = /\/charts\/([\w-]+)\.json$/.exec(req.url.split("?")[0]);
        if (!match || !kCharts.includes(match[1])) return next();
        res.setHeader("Content-Type", "application/json");
        fs.createReadStream(file(match[1])).pipe(res);
      });
    },
    generateBundle() {
      for (const name of kCharts)
        this.emitFile({
          type: "asset",
          fileName: `charts/${name}.json`,
          source: fs.readFileSync(file(name)),
        });
    },
  };
}

export default defineConfig({
  root: path.join(kRoot, "examples"),
  base: "./",
  publicDir: false,
  plugins: [sizeCharts()],
  build: {
    outDir: path.join(kRoot, "dist/examples"),
    emptyOutDir: true,
    rollupOptions: { input: { shop: path.join(kRoot, "examples/shop.html") } },
    chunkSizeWarningLimit: 800,
    assetsInlineLimit: (file) => (/\.(wasm|json)$/.test(file) ? false : undefined),
  },
  optimizeDeps: { exclude: ["bodyfit"] },
  server: { host: "127.0.0.1" },
});
