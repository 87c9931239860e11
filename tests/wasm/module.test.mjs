// The shipped wasm package, loaded through its public entry exactly as integrators import it.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFile } from "node:fs/promises";

import { createBodyfit, BodyfitError, ERROR_CODES } from "bodyfit";

const defaultBody = new URL("../../web/generated/default_body.bfm", import.meta.url);

test("createBodyfit loads the module and memoises it", async () => {
  const a = await createBodyfit();
  const b = await createBodyfit();
  assert.equal(a, b);
  assert.match(a.version, /^\d+\.\d+\.\d+$/);
  const pkg = JSON.parse(await readFile(new URL("../../wasm/package.json", import.meta.url)));
  assert.equal(a.version, pkg.version, "the module's version is its package's");
});

test("the JS error codes are exactly the C++ ones", async () => {
  const bodyfit = await createBodyfit();
  assert.deepEqual(bodyfit.errorCodes(), [...ERROR_CODES]);
});

test("decodeMesh returns the default body: 13,380 vertices, 1659 mm tall, feet on the floor", async () => {
  const bodyfit = await createBodyfit();
  const bytes = await readFile(defaultBody);
  const mesh = bodyfit.decodeMesh(bytes);
  assert.ok(mesh.positions instanceof Float32Array);
  assert.ok(mesh.indices instanceof Uint32Array);
  assert.equal(mesh.vertexCount, 13380);
  assert.equal(mesh.triangleCount, 26756);
  let minY = Infinity;
  let maxY = -Infinity;
  for (let i = 1; i < mesh.positions.length; i += 3) {
    minY = Math.min(minY, mesh.positions[i]);
    maxY = Math.max(maxY, mesh.positions[i]);
  }
  assert.ok(Math.abs(minY) < 1e-3, `min y ${minY}`);
  assert.ok(Math.abs(maxY - minY - 1659) <= 1, `height ${maxY - minY}`);
  assert.ok(mesh.indices.every((i) => i < mesh.vertexCount));
  // An ArrayBuffer works as well, and the result is a copy, not a view into wasm memory.
  const again = bodyfit.decodeMesh(
    bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.length),
  );
  assert.deepEqual(again.positions, mesh.positions);
  assert.notEqual(again.positions.buffer, mesh.positions.buffer);
});

test("bad bytes are BodyfitErrors with a code; wrong types are TypeErrors", async () => {
  const bodyfit = await createBodyfit();
  const bytes = new Uint8Array(await readFile(defaultBody));
  const expectCode = (input, code, pattern) =>
    assert.throws(
      () => bodyfit.decodeMesh(input),
      (e) => e instanceof BodyfitError && e.code === code && pattern.test(e.message),
    );
  expectCode(bytes.subarray(0, 10), "ModelFormat", /truncated/);
  expectCode(bytes.subarray(0, bytes.length - 1), "ModelFormat", /size/);
  const corrupt = bytes.slice();
  corrupt[1000] ^= 0xff;
  expectCode(corrupt, "ModelFormat", /checksum/);
  const version = bytes.slice();
  version[8] = 42;
  expectCode(version, "ModelVersion", /42/);
  const magic = bytes.slice();
  magic[0] = 0;
  expectCode(magic, "ModelFormat", /magic/);
  for (const wrong of [undefined, null, "bytes", 42, [1, 2, 3], new Float32Array(4)])
    assert.throws(() => bodyfit.decodeMesh(wrong), TypeError);
  assert.throws(() => createBodyfit("x"), TypeError);
});

test("a separate instance loads from explicit wasm bytes", async () => {
  const wasmBinary = await readFile(new URL("../../wasm/dist/bodyfit_core.wasm", import.meta.url));
  const own = await createBodyfit({ wasmBinary });
  assert.notEqual(own, await createBodyfit());
  assert.equal(own.decodeMesh(await readFile(defaultBody)).vertexCount, 13380);
});
