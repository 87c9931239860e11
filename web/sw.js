// The page's service worker (built into dist/sw.js by vite.config.js, which fills in the build's
// file list). A return visit, and a visit with no network, load from its cache; a new build
// downloads only the files whose content (so whose hashed name) changed.
//   - install: caches every file of the build that is not cached yet. Most come from the HTTP
//     cache (the page fetched them moments ago, immutable), the rest from the network.
//   - activate: drops cached files the build no longer has (older hashes).
//   - fetch: hashed files (`name-HASH.ext`) from the cache, else the network (and cached);
//     everything else (the page itself) from the network, else, offline, the cache.
const kFiles = "__BODYFIT_BUILD_FILES__";
const kBuild = "__BODYFIT_BUILD_ID__";
const kCache = "bodyfit";
const kHashed = /-[A-Za-z0-9_-]{8,}\.[a-z0-9]+$/;

const scopeUrl = (file) => new URL(file, self.registration.scope).href;
const wanted = () => new Set([scopeUrl("./"), ...kFiles.map(scopeUrl)]);

self.addEventListener("install", (event) => {
  event.waitUntil(
    (async () => {
      const cache = await caches.open(kCache);
      const have = new Set((await cache.keys()).map((r) => r.url));
      // The page itself always, its hashed files only when new.
      const missing = [...wanted()].filter((url) => !have.has(url) || !kHashed.test(url));
      await cache.addAll(missing);
      await self.skipWaiting();
    })(),
  );
});

self.addEventListener("activate", (event) => {
  event.waitUntil(
    (async () => {
      const cache = await caches.open(kCache);
      const keep = wanted();
      for (const request of await cache.keys())
        if (!keep.has(request.url)) await cache.delete(request);
      await self.clients.claim();
    })(),
  );
});

async function cacheFirst(request) {
  const cache = await caches.open(kCache);
  const hit = await cache.match(request);
  if (hit) return hit;
  const response = await fetch(request);
  if (response.ok) await cache.put(request, response.clone());
  return response;
}

async function networkFirst(request) {
  const cache = await caches.open(kCache);
  try {
    const response = await fetch(request);
    if (response.ok) await cache.put(request, response.clone());
    return response;
  } catch (err) {
    const hit = await cache.match(request, { ignoreSearch: true });
    if (hit) return hit;
    throw err;
  }
}

self.addEventListener("fetch", (event) => {
  const { request } = event;
  const url = new URL(request.url);
  if (request.method !== "GET" || url.origin !== self.location.origin) return;
  if (url.pathname.endsWith("/sw.js")) return;
  event.respondWith(kHashed.test(url.pathname) ? cacheFirst(request) : networkFirst(request));
});

// Which build this worker serves (tests read it from the cache names' contents).
self.addEventListener("message", (event) => {
  if (event.data === "bodyfit-build") event.source?.postMessage({ build: kBuild });
});
