// Progressive loading over HTTP, as the app uses it: the worker downloads a packed model from a
// server that sends it slowly, reports its bytes as they arrive, hands out a preview model (the
// file's leading components) before the whole file is in, and then the whole model. The preview's
// linear body is close to the whole model's (the rest refines it, no jump), and every prefix of
// the file is either "not yet" (null) or a model — never an error, never a crash.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import http from "node:http";

import { createBodyfit, createBodyfitWorker } from "bodyfit";
import { inputs, modelBytes } from "./helpers.mjs";

let server;
let url;
let file;
let release; // resolves the held-back rest of the file
let held;

before(async () => {
  file = await modelBytes("female");
  // 64 KB every 15 ms up to 70 % of the file, then nothing until the test releases the rest: the
  // preview is then certainly answered by the preview model, whatever the machine's load.
  server = http.createServer((req, res) => {
    res.writeHead(200, {
      "Content-Type": "application/octet-stream",
      "Content-Length": file.length,
    });
    let at = 0;
    const send = async () => {
      if (at >= file.length) return res.end();
      if (at >= 0.7 * file.length) await held;
      res.write(file.subarray(at, at + 65536));
      at += 65536;
      setTimeout(send, 15);
    };
    send();
  });
  await new Promise((resolve) => server.listen(0, "127.0.0.1", resolve));
  url = `http://127.0.0.1:${server.address().port}/female.bfmodel`;
});

after(() => new Promise((resolve) => server.close(resolve)));

test("a slow download: progress as it arrives, a preview before the whole, then the whole", async () => {
  const worker = await createBodyfitWorker();
  try {
    held = new Promise((resolve) => (release = resolve));
    const giveUp = setTimeout(() => release(), 20_000); // no preview: the assertions below say so
    const updates = [];
    let previewLinear = null;
    let previewAt = null;
    const whole = await worker.loadModel(url, {
      onProgress: (p) => {
        updates.push({ loaded: p.loaded, total: p.total, preview: Boolean(p.preview) });
        if (p.preview) {
          previewAt = p.loaded;
          previewLinear = p.preview.estimate(inputs.five, { stages: "linear" });
          previewLinear.finally(release);
        }
      },
    });
    clearTimeout(giveUp);
    const loaded = updates.map((u) => u.loaded);
    assert.ok(updates.length >= 5, `progress messages: ${updates.length}`);
    assert.deepEqual(
      loaded,
      [...loaded].sort((a, b) => a - b),
      "loaded only grows",
    );
    assert.equal(updates.at(-1).loaded, file.length);
    assert.ok(
      updates.every((u) => u.total === null || u.total === file.length),
      "total = file size",
    );
    assert.ok(previewLinear, "a preview came");
    assert.ok(previewAt < file.length, `the preview came at ${previewAt} of ${file.length} bytes`);
    console.log(
      `# preview at ${previewAt} of ${file.length} bytes (${((100 * previewAt) / file.length).toFixed(1)} %)`,
    );

    const early = await previewLinear;
    const late = whole.estimate(inputs.five, { stages: "linear" });
    const final = await late;
    assert.equal(early.positions.length, final.positions.length);
    let max = 0;
    for (let i = 0; i < early.positions.length; i += 3)
      max = Math.max(
        max,
        Math.hypot(
          early.positions[i] - final.positions[i],
          early.positions[i + 1] - final.positions[i + 1],
          early.positions[i + 2] - final.positions[i + 2],
        ),
      );
    console.log(`# preview vs whole linear body: max vertex distance ${max.toFixed(2)} mm`);
    assert.ok(max > 0, "the preview is a model of fewer components");
    assert.ok(max < 25, `the whole model refines the preview, no jump (max ${max} mm)`);
    const full = await whole.estimate(inputs.five, { stages: "full" });
    for (const [name, value] of Object.entries(inputs.five))
      assert.ok(Math.abs(full.achieved[name] - value) < 1, `${name} met by the whole model`);
  } finally {
    worker.dispose();
  }
});

test("every prefix of the file is null (not yet) or a model with the leading components", async () => {
  const bodyfit = await createBodyfit();
  const whole = bodyfit.loadModelBytes(file);
  let models = 0;
  let lastComponents = 0;
  for (let size = 0; size <= file.length; size += 49999) {
    const loaded = bodyfit.loadModelPrefix(file.subarray(0, size));
    if (loaded === null) {
      assert.equal(models, 0, `${size} B: once a prefix gave a model, longer ones do too`);
      continue;
    }
    models++;
    assert.equal(loaded.fileBytes, file.length);
    const { model } = loaded;
    assert.ok(model.components >= lastComponents, "more bytes, no fewer components");
    assert.ok(model.components <= whole.components);
    lastComponents = model.components;
    const body = model.estimate(inputs.two, { stages: "linear" });
    assert.ok(body.positions.every(Number.isFinite));
    model.dispose();
  }
  assert.ok(models > 3, `prefixes that gave a model: ${models}`);
  const all = bodyfit.loadModelPrefix(file);
  assert.equal(all.model.components, whole.components, "the whole file is the whole model");
  all.model.dispose();
  whole.dispose();
});

test("the full estimate the worker runs ahead after a first linear one is the one asked for", async () => {
  const worker = await createBodyfitWorker();
  const bodyfit = await createBodyfit();
  try {
    const local = bodyfit.loadModelBytes(file);
    const remote = await worker.loadModel(file);
    const linear = await remote.estimate(inputs.five, { stages: "linear" });
    assert.equal(linear.stages, "linear");
    // The same measurements: answered with the body run ahead, identical to one run on request.
    const full = await remote.estimate(inputs.five, { stages: "full" });
    const expected = local.estimate(inputs.five, { stages: "full" });
    assert.equal(full.stages, "full");
    assert.deepEqual(full.positions, expected.positions);
    assert.deepEqual(full.achieved, expected.achieved);
    // Other measurements after it: their own body, not the one run ahead.
    const other = await remote.estimate(inputs.two, { stages: "full" });
    assert.deepEqual(other.positions, local.estimate(inputs.two, { stages: "full" }).positions);
    local.dispose();
  } finally {
    worker.dispose();
  }
});
