// The public entry of the bodyfit package: the same import works in browsers, Web Workers and
// Node >= 20. The wasm module is built for web and worker environments (docs/toolchain.md §2);
// under node the loader reads the .wasm itself and hands it over as wasmBinary. This file is the
// friendly layer over the raw embind names (manifold's bindings.js idiom): argument checks,
// BodyfitError, plain result objects; the types and their documentation are in ../index.d.ts.
import createBodyfitModule from "../dist/bodyfit_core.mjs";
import { MeshoptDecoder } from "meshoptimizer/decoder";
import { asBytes, checkMeasurements, checkOptions, isNode, readSource } from "./args.js";
import {
  BodyfitError,
  ERROR_CODES,
  SupersededError,
  WorkerCrashedError,
  unwrap,
} from "./errors.js";
import { loadSizing, loadSizingJson, sizingOfModel } from "./sizing.js";

export { BodyfitError, ERROR_CODES, SupersededError, WorkerCrashedError };
export { createBodyfitWorker } from "./worker_client.js";

let defaultInstance = null;

// Frees the wasm side of a model that was garbage-collected without dispose().
const unreleased =
  typeof FinalizationRegistry === "function"
    ? new FinalizationRegistry((handle) => handle.delete())
    : null;

async function nodeWasmBinary() {
  // A computed specifier keeps bundlers (Vite) from trying to resolve node builtins for the web.
  const fsModule = "node:fs/promises";
  const { readFile } = await import(/* @vite-ignore */ fsModule);
  return readFile(new URL("../dist/bodyfit_core.wasm", import.meta.url));
}

function now() {
  return globalThis.performance?.now() ?? Date.now();
}

class Model {
  #handle;
  #faces;

  constructor(handle) {
    this.#handle = handle;
    const info = handle._info();
    this.sex = info.sex === "female" || info.sex === "male" ? info.sex : null;
    this.measurementNames = Object.freeze(info.measurementNames);
    this.measurements = Object.freeze(info.measurements.map((m) => Object.freeze(m)));
    this.vertexCount = info.vertexCount;
    this.triangleCount = info.triangleCount;
    this.components = info.components;
    this.faces = info.faces;
    this.#faces = info.faces.slice();
    // The skeleton (docs/rigging.md): bone names (VRM humanoid), parents, skin (4 per vertex), or
    // null for a model file without a rig.
    this.rig = info.rig
      ? Object.freeze({
          bones: Object.freeze(info.rig.bones),
          parents: Object.freeze(info.rig.parents),
          skinJoints: info.rig.skinJoints,
          skinWeights: info.rig.skinWeights,
        })
      : null;
    this.meanBody = {
      positions: info.meanPositions,
      joints: info.rig ? info.rig.meanJoints : null,
      indices: info.faces.slice(),
      normals: info.meanNormals,
      vertexCount: info.vertexCount,
      triangleCount: info.triangleCount,
    };
    unreleased?.register(this, handle, this);
  }

  get disposed() {
    return this.#handle === null;
  }

  estimate(measurements, options) {
    const { names, values } = checkMeasurements(measurements);
    const { stages, explain, timeBudgetMs } = checkOptions(options);
    if (this.#handle === null)
      throw new BodyfitError("InvalidArgument", "this model has been disposed");
    const start = now();
    const raw = unwrap(this.#handle._estimate(names, values, stages, explain, timeBudgetMs));
    return {
      positions: raw.positions,
      joints: raw.joints,
      indices: this.#faces.slice(),
      normals: raw.normals,
      vertexCount: this.vertexCount,
      triangleCount: this.triangleCount,
      stages,
      requested: raw.requested,
      achieved: raw.achieved,
      predicted: raw.predicted,
      explain: raw.explain,
      timings: { ...raw.timings, total: now() - start },
      warnings: raw.warnings,
      converged: raw.converged,
      iterations: raw.iterations,
    };
  }

  /** The rig's joints (Float32Array xyz, mm) of a body of this model's topology. */
  joints(positions) {
    if (this.#handle === null)
      throw new BodyfitError("InvalidArgument", "this model has been disposed");
    if (!(positions instanceof Float32Array))
      throw new BodyfitError(
        "InvalidArgument",
        "joints(positions): positions must be a Float32Array",
      );
    return unwrap(this.#handle._joints(positions)).joints;
  }

  /** The model's sizing model (size recommendation; sizing.js): a Sizing to dispose. */
  sizing() {
    return sizingOfModel(this.#handle);
  }

  dispose() {
    if (this.#handle === null) return;
    unreleased?.unregister(this);
    this.#handle.delete();
    this.#handle = null;
  }
}

class Bodyfit {
  #raw;
  constructor(raw) {
    this.#raw = raw;
    this.version = raw._version();
  }

  async loadModel(source) {
    return this.loadModelBytes(await readSource(source));
  }

  loadModelBytes(bytes) {
    const data = asBytes(bytes, "model bytes");
    const handle = new this.#raw._Model();
    try {
      unwrap(handle._load(data));
      return new Model(handle);
    } catch (e) {
      handle.delete();
      throw e;
    }
  }

  /**
   * The model a prefix of a packed model file holds (its first bytes, e.g. of a download still
   * arriving): {model, fileBytes} with the leading components that have arrived, or null while the
   * prefix holds none yet. Bad bytes throw as loadModelBytes does.
   */
  loadModelPrefix(bytes) {
    const data = asBytes(bytes, "model bytes");
    const handle = new this.#raw._Model();
    try {
      const raw = handle._loadPrefix(data);
      if (raw.code === "ModelFormat" && raw.message.includes(": incomplete")) {
        handle.delete();
        return null;
      }
      unwrap(raw);
      return { model: new Model(handle), fileBytes: raw.fileBytes };
    } catch (e) {
      handle.delete();
      throw e;
    }
  }

  /** A sizing model (`bodyfit-sizing/1`) from a URL, a path, its text, bytes or object. */
  loadSizing(source) {
    return loadSizing(this.#raw, source);
  }

  loadSizingJson(source) {
    return loadSizingJson(this.#raw, source);
  }

  /** Decodes a .bfm mesh (bodyfit's binary mesh) into arrays three.js can draw. */
  decodeMesh(bytes) {
    const { positions, indices } = unwrap(this.#raw._decodeMesh(asBytes(bytes, "bytes")));
    return {
      positions,
      indices,
      vertexCount: positions.length / 3,
      triangleCount: indices.length / 3,
    };
  }

  /** The C++ error code names, as the module itself reports them. */
  errorCodes() {
    return this.#raw._errorCodes();
  }

  memory() {
    return this.#raw._memory();
  }

  /** Test hook of the worker's crash restart: traps (WebAssembly.RuntimeError). Not public. */
  _trapForTesting() {
    this.#raw._trapForTesting();
  }
}

async function instantiate(options) {
  const moduleArgs = {};
  if (options.wasmBinary) moduleArgs.wasmBinary = asBytes(options.wasmBinary, "wasmBinary");
  else if (options.wasmUrl) moduleArgs.locateFile = () => String(options.wasmUrl);
  else if (isNode) moduleArgs.wasmBinary = await nodeWasmBinary();
  // The model file's codecs are meshoptimizer's npm decoders, which the module calls back
  // (wasm/vertex_codec_js.cpp): both start together.
  const [raw] = await Promise.all([createBodyfitModule(moduleArgs), MeshoptDecoder.ready]);
  raw.meshoptDecodeVertexBuffer = MeshoptDecoder.decodeVertexBuffer;
  raw.meshoptDecodeIndexBuffer = MeshoptDecoder.decodeIndexBuffer;
  return new Bodyfit(raw);
}

/**
 * Loads the wasm module. Without options the instance is shared (memoised); pass
 * { wasmUrl } or { wasmBinary } to load a separate instance from elsewhere.
 */
export function createBodyfit(options = {}) {
  if (options === null || typeof options !== "object")
    throw new TypeError("createBodyfit(options): options must be an object");
  if (options.wasmUrl !== undefined && typeof options.wasmUrl !== "string")
    if (!(options.wasmUrl instanceof URL))
      throw new TypeError("createBodyfit(options): wasmUrl must be a string or a URL");
  if (options.wasmUrl || options.wasmBinary) return instantiate(options);
  if (!defaultInstance) {
    defaultInstance = instantiate(options);
    defaultInstance.catch(() => (defaultInstance = null)); // a failed load can be retried
  }
  return defaultInstance;
}
