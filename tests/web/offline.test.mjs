// The model over a network, as a new and a returning visitor meets it: on a slow link the status
// says how much of the model has loaded and a first body is painted before the whole file has
// arrived; a return visit takes every hashed file from the service worker's cache (the server sees
// none of them again); a visit with no network at all still shows the body. And what any static
// host must be told (docs/deploying.md): immutable hashed names, a revalidated page, and the
// precompressed copies sent only to clients that accept them, byte-identical once decoded.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import http from "node:http";
import path from "node:path";
import zlib from "node:zlib";
import { startServer } from "../../tools/serve.mjs";
import {
  kDistDir,
  kResultsDir,
  assertCleanLog,
  openPage,
  shootViewport,
  startBrowser,
  waitForFullBody,
} from "./helpers.mjs";

const kHashed = /-[A-Za-z0-9_-]{8,}\.[a-z0-9]+$/;
let browser;
let recording; // the server the tests visit
const served = []; // {path, status, bytes} of every response the server sent

before(async () => {
  fs.mkdirSync(kResultsDir, { recursive: true });
  // Service workers run here (the other browser tests block them: page.route cannot see the
  // requests a service worker makes), and a server whose every response is recorded.
  browser = await startBrowser({ contextOptions: { serviceWorkers: "allow" } });
  recording = await startServer({ dir: kDistDir, onResponse: (r) => served.push(r) });
});

after(async () => {
  await browser?.close();
  await recording?.close();
});

test("slow link: the status counts the model's bytes, and a body is painted before the file is whole", async () => {
  const page = await browser.context.newPage();
  // Every text the load-progress line shows, recorded as it changes.
  await page.addInitScript(() => {
    window.__progressTexts = [];
    new MutationObserver(() => {
      const text = document.getElementById("load-progress")?.textContent;
      if (text && window.__progressTexts.at(-1) !== text) window.__progressTexts.push(text);
    }).observe(document, { subtree: true, childList: true, characterData: true });
  });
  const cdp = await page.context().newCDPSession(page);
  await cdp.send("Network.enable");
  await cdp.send("Network.emulateNetworkConditions", {
    offline: false,
    latency: 40,
    downloadThroughput: (4e6 / 8) * 0.9, // 4 Mbps, as Lighthouse derates its profiles
    uploadThroughput: (1e6 / 8) * 0.9,
  });
  await page.goto(recording.url);
  await waitForFullBody(page);
  const { marks, texts } = await page.evaluate(() => ({
    marks: window.__bodyfit.marks,
    texts: window.__progressTexts,
  }));
  console.log(`# progress texts: ${texts.length}, e.g. ${JSON.stringify(texts.slice(0, 3))}`);
  console.log(`# painted ${marks.painted} ms, whole model ${marks.modelArrived} ms`);
  const percents = texts
    .map((t) => /^model (\d+) % loaded \(([\d,]+) of ([\d,]+) KB\)$/.exec(t))
    .filter(Boolean)
    .map((m) => Number(m[1]));
  assert.ok(percents.length >= 3, `progress shown as the file arrives: ${JSON.stringify(texts)}`);
  assert.deepEqual(
    percents,
    [...percents].sort((a, b) => a - b),
    "the share only grows",
  );
  assert.equal(await page.textContent("#load-progress"), "", "nothing left to say once loaded");
  assert.ok(marks.painted < marks.modelArrived, "the first body before the whole file");
  assert.ok(marks.wholeModel >= marks.modelArrived, "then the whole model refines it");
  await cdp.send("Network.emulateNetworkConditions", {
    offline: false,
    latency: 0,
    downloadThroughput: -1,
    uploadThroughput: -1,
  });
  await page.close();
});

test("return visit from the service worker's cache; a visit with no network shows the body", async () => {
  const { page, log } = await openPage(browser.context, recording.url);
  await waitForFullBody(page);
  // The worker installs once the first body is on screen; `ready` resolves when it is active,
  // i.e. once install has cached the whole build.
  await page.evaluate(() => navigator.serviceWorker.ready);
  const cached = await page.evaluate(async () =>
    (await (await caches.open("bodyfit")).keys()).map((r) => new URL(r.url).pathname),
  );
  for (const file of ["models/female", "models/male", "assets/index", ".wasm"])
    assert.ok(
      cached.some((p) => p.includes(file)),
      `${file} cached (${cached.length} files)`,
    );

  served.length = 0;
  await page.reload();
  await waitForFullBody(page);
  const fromNetwork = served.filter((r) => kHashed.test(r.path)).map((r) => r.path);
  console.log(
    `# return visit: ${served.length} responses from the server: ${served.map((r) => r.path)}`,
  );
  assert.deepEqual(fromNetwork, [], "no hashed file fetched again");
  assert.ok(
    served.every((r) => r.bytes < 20_000),
    "only the page (and the worker's update check) came from the network",
  );

  await browser.context.setOffline(true);
  try {
    served.length = 0;
    await page.reload();
    const hook = await waitForFullBody(page);
    assert.equal(hook.state, "ready");
    assert.deepEqual(served, [], "nothing reached the server");
    await shootViewport(page, "app-offline");
    assertCleanLog({ ...log, failedRequests: [] }); // offline, the worker's update check fails
  } finally {
    await browser.context.setOffline(false);
    await page.close();
  }
});

function get(url, headers = {}) {
  return new Promise((resolve, reject) => {
    http
      .get(url, { headers }, (res) => {
        const chunks = [];
        res.on("data", (c) => chunks.push(c));
        res.on("end", () =>
          resolve({ headers: res.headers, status: res.statusCode, body: Buffer.concat(chunks) }),
        );
      })
      .on("error", reject);
  });
}

test("serve.mjs: hashed files immutable, the page revalidated, precompressed copies only when accepted", async () => {
  const all = fs.readdirSync(path.join(kDistDir, "models")).filter((f) => f.endsWith(".bfmodel"));
  const models = all.filter((f) => kHashed.test(f));
  assert.equal(models.length, 2, `two hashed models: ${all}`);
  // The stable names the size advisor's model-base folder needs: revalidated, never immutable.
  for (const name of ["female.bfmodel", "male.bfmodel"]) {
    assert.ok(all.includes(name), `models/${name} for embedders`);
    const stable = await get(new URL(`models/${name}`, recording.url).href);
    assert.equal(stable.headers["cache-control"], "no-cache");
  }
  for (const name of models) assert.match(name, /^(female|male)-[A-Za-z0-9_-]{8,}\.bfmodel$/);
  const file = `models/${models[0]}`;
  const raw = fs.readFileSync(path.join(kDistDir, file));
  const url = new URL(file, recording.url).href;

  const plain = await get(url);
  assert.equal(plain.headers["cache-control"], "public, max-age=31536000, immutable");
  assert.equal(plain.headers["content-encoding"], undefined);
  assert.ok(plain.body.equals(raw));
  const br = await get(url, { "accept-encoding": "gzip, br" });
  assert.equal(br.headers["content-encoding"], "br");
  assert.ok(zlib.brotliDecompressSync(br.body).equals(raw), "the .br copy is the file");
  const gz = await get(url, { "accept-encoding": "gzip" });
  assert.equal(gz.headers["content-encoding"], "gzip");
  assert.ok(zlib.gunzipSync(gz.body).equals(raw), "the .gz copy is the file");
  assert.notEqual(br.headers.etag, plain.headers.etag, "each encoding has its own ETag");
  console.log(`# ${file}: ${raw.length} B, gzip ${gz.body.length} B, br ${br.body.length} B`);

  const page = await get(recording.url);
  assert.equal(page.headers["cache-control"], "no-cache");
  const revalidated = await get(recording.url, { "if-none-match": page.headers.etag });
  assert.equal(revalidated.status, 304);
});
