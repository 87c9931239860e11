// The worker: the real worker script (bodyfit/worker) under node:worker_threads, driven by the
// package's client: same results as the main thread, latest wins, typed errors across the
// boundary, and restart after a WebAssembly.RuntimeError with the models loaded again.
import { test } from "node:test";
import assert from "node:assert/strict";
import http from "node:http";
import { copyFileSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

import {
  createBodyfit,
  createBodyfitWorker,
  BodyfitError,
  SupersededError,
  WorkerCrashedError,
} from "bodyfit";
import { createWorkerHandler } from "../../wasm/src/worker_handler.js";
import { inputs, modelBytes, modelPath } from "./helpers.mjs";

test("a worker model has the main-thread model's facts and gives the same bodies", async () => {
  const worker = await createBodyfitWorker();
  try {
    const bodyfit = await createBodyfit();
    assert.equal(worker.version, bodyfit.version);
    const local = await bodyfit.loadModel(modelPath("female"));
    const remote = await worker.loadModel(modelPath("female"));
    for (const key of ["sex", "vertexCount", "triangleCount", "components"])
      assert.equal(remote[key], local[key], key);
    assert.deepEqual(remote.measurementNames, local.measurementNames);
    assert.deepEqual(remote.measurements, local.measurements);
    assert.deepEqual(remote.faces, local.faces);
    assert.deepEqual(remote.meanBody.positions, local.meanBody.positions);
    const a = local.estimate(inputs.five, { stages: "full" });
    const b = await remote.estimate(inputs.five, { stages: "full" });
    assert.deepEqual(b.positions, a.positions);
    assert.deepEqual(b.normals, a.normals);
    assert.deepEqual(b.indices, a.indices);
    assert.deepEqual(b.achieved, a.achieved);
    assert.deepEqual(b.predicted, a.predicted);
    assert.deepEqual(b.explain, a.explain);
    local.dispose();
    remote.dispose();
    assert.equal(remote.disposed, true);
    await assert.rejects(remote.estimate(inputs.two), (e) => e instanceof BodyfitError);
  } finally {
    worker.dispose();
  }
});

test("latest wins: queued estimates are superseded by newer ones for the same model", async () => {
  const worker = await createBodyfitWorker();
  try {
    const female = await worker.loadModel(modelPath("female"));
    const male = await worker.loadModel(await modelBytes("male"));
    assert.equal(male.sex, "male");
    const statures = [1600, 1620, 1640, 1660, 1680];
    // The first goes to the worker at once; the next three wait and are replaced in turn.
    const requests = statures.map((stature) => female.estimate({ stature }, { stages: "full" }));
    const other = male.estimate({ stature: 1800 }, { stages: "linear" }); // another model's slot
    const outcomes = await Promise.allSettled(requests);
    assert.equal(outcomes[0].status, "fulfilled");
    assert.equal(outcomes[0].value.requested.stature, 1600);
    for (const o of outcomes.slice(1, 4)) {
      assert.equal(o.status, "rejected");
      assert.ok(o.reason instanceof SupersededError, String(o.reason));
      assert.equal(o.reason.code, "Superseded");
    }
    assert.equal(outcomes[4].status, "fulfilled");
    assert.equal(outcomes[4].value.requested.stature, 1680);
    assert.ok(Math.abs(outcomes[4].value.achieved.stature - 1680) <= 4);
    assert.equal((await other).requested.stature, 1800);
  } finally {
    worker.dispose();
  }
});

test("errors cross the worker typed: TypeError before posting, BodyfitError with its code", async () => {
  const worker = await createBodyfitWorker();
  try {
    const model = await worker.loadModel(modelPath("female"));
    await assert.rejects(model.estimate({ stature: "1700" }), TypeError);
    await assert.rejects(model.estimate(null), TypeError);
    await assert.rejects(model.estimate(inputs.two, { stages: 3 }), TypeError);
    await assert.rejects(
      model.estimate({ stature: 5000 }),
      (e) =>
        e instanceof BodyfitError &&
        e.code === "MeasurementOutOfRange" &&
        /stature/.test(e.message),
    );
    await assert.rejects(
      model.estimate({ height: 1700 }),
      (e) => e instanceof BodyfitError && e.code === "InvalidArgument" && /height/.test(e.message),
    );
    const bytes = await modelBytes("female");
    await assert.rejects(
      worker.loadModel(bytes.subarray(0, 1000)),
      (e) => e instanceof BodyfitError && e.code === "ModelFormat",
    );
    await assert.rejects(worker.loadModel(new Float32Array(4)), TypeError);
    await assert.rejects(worker.loadModel("/no/such/model.bfmodel"), (e) => e.code === "Io");
    // The worker is still fine after all that.
    assert.equal((await model.estimate(inputs.two, { stages: "linear" })).requested.stature, 1700);
  } finally {
    worker.dispose();
  }
});

test("a WebAssembly.RuntimeError restarts the worker and reloads its models", async () => {
  const worker = await createBodyfitWorker();
  try {
    const female = await worker.loadModel(modelPath("female"));
    const male = await worker.loadModel(modelPath("male"));
    const before = await female.estimate(inputs.ten, { stages: "full" });
    const restarted = [];
    worker.onrestart = (n) => restarted.push(n);
    // A request in the worker when it crashes rejects with WorkerCrashedError ...
    const crash = worker._crashForTesting();
    const caught = assert.rejects(
      female.estimate(inputs.two, { stages: "full" }),
      (e) => e instanceof WorkerCrashedError && /crashed/.test(e.message),
    );
    await crash;
    await caught;
    assert.equal(worker.restarts, 1);
    assert.deepEqual(restarted, [1]);
    // ... and afterwards both models work again, with the same results as before.
    const after = await female.estimate(inputs.ten, { stages: "full" });
    assert.deepEqual(after.positions, before.positions);
    assert.equal((await male.estimate(inputs.two, { stages: "linear" })).requested.stature, 1700);
    // A disposed model is not reloaded by a later restart.
    male.dispose();
    await worker._crashForTesting();
    assert.equal(worker.restarts, 2);
    assert.equal((await female.estimate(inputs.two, { stages: "linear" })).requested.stature, 1700);
  } finally {
    worker.dispose();
  }
});

test("dispose rejects what is pending; a disposed worker refuses work", async () => {
  const worker = await createBodyfitWorker();
  const model = await worker.loadModel(modelPath("female"));
  const running = model.estimate(inputs.ten, { stages: "full" });
  const queued = model.estimate(inputs.two, { stages: "full" });
  worker.dispose();
  await assert.rejects(running, SupersededError);
  await assert.rejects(queued, SupersededError);
  await assert.rejects(worker.loadModel(modelPath("female")), BodyfitError);
  await assert.rejects(model.estimate(inputs.two), BodyfitError);
});

test("the worker handler answers every request once, in order, and 'crashed' after a trap", async () => {
  const posted = [];
  const handle = createWorkerHandler((message) => posted.push(message));
  const bytes = (await modelBytes("female")).slice().buffer;
  await Promise.all([
    handle({ type: "estimate", id: 1, modelId: 1, measurements: {}, options: {} }),
    handle({ type: "init", id: 2 }),
    handle({ type: "loadModel", id: 3, modelId: 7, bytes }),
    handle({ type: "estimate", id: 4, modelId: 7, measurements: inputs.two, options: {} }),
    handle({ type: "estimate", id: 5, modelId: 8, measurements: inputs.two, options: {} }),
    handle({ type: "bogus", id: 6 }),
    handle({ type: "disposeModel", id: 7, modelId: 7 }),
    handle({ type: "crashForTesting", id: 8 }),
    handle({ type: "init", id: 9 }),
  ]);
  assert.deepEqual(
    posted.map((m) => [m.id, m.type]),
    [
      [1, "error"],
      [2, "ready"],
      [3, "model"],
      [4, "result"],
      [5, "error"],
      [6, "error"],
      [7, "disposed"],
      [8, "crashed"],
      [9, "crashed"],
    ],
  );
  assert.equal(posted[0].error.name, "Error");
  assert.equal(posted[2].info.measurementNames.length, 24);
  assert.equal(posted[3].result.requested.stature, 1700);
  assert.equal(posted[5].error.name, "TypeError");
  assert.match(posted[7].message, /crashed/);
});

test("preloaded models are loaded by the worker before they are asked for, once each", async () => {
  const dir = mkdtempSync(join(tmpdir(), "bodyfit-preload-"));
  const copy = join(dir, "female.bfmodel");
  copyFileSync(modelPath("female"), copy);
  const missing = join(dir, "missing.bfmodel");
  const worker = await createBodyfitWorker({ preload: [copy, missing] });
  try {
    // Through the client: the preloaded model gives the bodies of one loaded from bytes.
    const preloaded = await worker.loadModel(copy);
    const fromBytes = await worker.loadModel(await modelBytes("female"));
    const a = await preloaded.estimate(inputs.five, { stages: "full" });
    const b = await fromBytes.estimate(inputs.five, { stages: "full" });
    assert.deepEqual(a.positions, b.positions);
    await assert.rejects(
      worker.loadModel(missing),
      (e) => e.code === "Io" && /missing/.test(e.message),
    );
    // Its bytes came back from the worker: a restart reloads it.
    await worker._crashForTesting();
    assert.equal(worker.restarts, 1);
    const after = await preloaded.estimate(inputs.five, { stages: "full" });
    assert.deepEqual(after.positions, a.positions);

    // The handler, with a server that answers once: init starts the preload's download (and does
    // not wait for it: a progressive load streams it), the first loadModel takes that download,
    // the second fetches again, and the server refuses.
    const file = await modelBytes("female");
    let requests = 0;
    const server = http.createServer((req, res) => {
      requests++;
      if (requests > 1) return res.writeHead(404).end();
      res.writeHead(200, { "Content-Length": file.length }).end(file);
    });
    await new Promise((resolve) => server.listen(0, "127.0.0.1", resolve));
    const url = `http://127.0.0.1:${server.address().port}/female.bfmodel`;
    try {
      const posted = [];
      const handle = createWorkerHandler((message) => posted.push(message));
      await handle({ type: "init", id: 1, preload: [url] });
      await handle({ type: "loadModel", id: 2, modelId: 1, url });
      await handle({ type: "loadModel", id: 3, modelId: 2, url });
      assert.deepEqual(
        posted.map((m) => m.type),
        ["ready", "model", "error"],
      );
      assert.equal(requests, 2, "the preload's download, then one fetch");
      assert.equal(posted[1].info.sex, "female");
      assert.deepEqual(new Uint8Array(posted[1].bytes), file);
      assert.equal(posted[2].error.code, "Io");
    } finally {
      await new Promise((resolve) => server.close(resolve));
    }
  } finally {
    worker.dispose();
    rmSync(dir, { recursive: true, force: true });
  }
});

test("preload is checked before a worker starts", async () => {
  await assert.rejects(createBodyfitWorker({ preload: "female.bfmodel" }), TypeError);
  await assert.rejects(createBodyfitWorker({ preload: [42] }), /preload\[0\]/);
  await assert.rejects(createBodyfitWorker({ preload: [""] }), TypeError);
});
