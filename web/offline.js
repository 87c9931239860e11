// Registers the service worker the build writes (dist/sw.js; vite.config.js): after it, a return
// visit and an offline visit load the page from its cache. Only in a build (the dev server has no
// sw.js), and only once the first body is on screen, so that its install — which fetches the
// build's other files, e.g. the other sex's model — never competes with the first body.
export function registerOffline() {
  if (!import.meta.env.PROD || !("serviceWorker" in navigator)) return;
  navigator.serviceWorker
    .register("./sw.js", { scope: "./" })
    .catch((err) => console.warn("bodyfit: no offline support:", err.message));
}
