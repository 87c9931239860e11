// The public entry of the bodyfit package: the same import works in browsers, Web Workers and
// Node >= 20. The wasm module is built for web and worker environments (TOOLCHAIN.md); under
// node the loader reads the .wasm itself and hands it over as wasmBinary.
import createBodyfitModule from "../dist/bodyfit_core.mjs";
import { BodyfitError, ERROR_CODES, unwrap } from "./errors.js";

export { BodyfitError, ERROR_CODES };

const isNode = typeof process !== "undefined" && !!process.versions?.node;
let defaultInstance = null;

async function nodeWasmBinary() {
  // A computed specifier keeps bundlers (Vite) from trying to resolve node builtins for the web.
  const fsModule = "node:fs/promises";
  const { readFile } = await import(/* @vite-ignore */ fsModule);
  return readFile(new URL("../dist/bodyfit_core.wasm", import.meta.url));
}

function asBytes(bytes, what) {
  if (bytes instanceof Uint8Array) return bytes;
  if (bytes instanceof ArrayBuffer) return new Uint8Array(bytes);
  throw new TypeError(`${what} must be a Uint8Array or an ArrayBuffer, got ${typeof bytes}`);
}

class Bodyfit {
  #raw;
  constructor(raw) {
    this.#raw = raw;
    this.version = raw._version();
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
}

async function instantiate(options) {
  const moduleArgs = {};
  if (options.wasmBinary) moduleArgs.wasmBinary = asBytes(options.wasmBinary, "wasmBinary");
  else if (options.wasmUrl) moduleArgs.locateFile = () => String(options.wasmUrl);
  else if (isNode) moduleArgs.wasmBinary = await nodeWasmBinary();
  return new Bodyfit(await createBodyfitModule(moduleArgs));
}

/**
 * Loads the wasm module. Without options the instance is shared (memoised); pass
 * { wasmUrl } or { wasmBinary } to load a separate instance from elsewhere.
 */
export function createBodyfit(options = {}) {
  if (options === null || typeof options !== "object")
    throw new TypeError("createBodyfit(options): options must be an object");
  if (options.wasmUrl || options.wasmBinary) return instantiate(options);
  if (!defaultInstance) {
    defaultInstance = instantiate(options);
    defaultInstance.catch(() => (defaultInstance = null)); // a failed load can be retried
  }
  return defaultInstance;
}
