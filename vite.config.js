// Vite config for the bodyfit page. The app lives in web/ and builds to dist/ with relative URLs
// (base './'), so dist/ works from any static server and any sub-path. Nothing is fetched from other
// origins: three.js, the wasm module and the body asset are all bundled or emitted next to the page.
import { defineConfig } from "vite";

export default defineConfig({
  root: "web",
  base: "./",
  publicDir: false,
  build: {
    outDir: "../dist",
    emptyOutDir: true,
    // three.js alone is ~550 kB minified; one app chunk of that size is expected, not a mistake.
    chunkSizeWarningLimit: 800,
    // Keep the .bfm asset and the .wasm as real files (fetched, cached, hashed), never data: URLs.
    assetsInlineLimit: (file) => (/\.(bfm|wasm)$/.test(file) ? false : undefined),
  },
  // Emscripten's `new URL('x.wasm', import.meta.url)` must stay next to its module: don't pre-bundle.
  optimizeDeps: { exclude: ["bodyfit"] },
  server: { host: "127.0.0.1" },
  preview: { host: "127.0.0.1" },
});
