// Argument checks shared by the main-thread API and the worker client: shapes (types) fail here
// as TypeError / RangeError before anything crosses into wasm or a worker; values (names,
// ranges) are the core's to judge and come back as BodyfitError. Also the one test for node.
import { BodyfitError } from "./errors.js";

export const isNode = typeof process !== "undefined" && !!process.versions?.node;
const OPTION_NAMES = ["stages", "explain", "timeBudgetMs"];

function describe(value) {
  if (value === null) return "null";
  if (Array.isArray(value)) return "an array";
  if (ArrayBuffer.isView(value)) return `a ${value.constructor.name}`;
  if (typeof value === "object") return `a ${value.constructor?.name ?? "null-prototype"} object`;
  return `${typeof value} ${String(value).slice(0, 40)}`;
}

function isPlainObject(value) {
  if (value === null || typeof value !== "object") return false;
  const proto = Object.getPrototypeOf(value);
  return proto === Object.prototype || proto === null;
}

/** Bytes as a Uint8Array (no copy); TypeError for anything but a Uint8Array or an ArrayBuffer. */
export function asBytes(bytes, what) {
  if (bytes instanceof Uint8Array) return bytes;
  if (bytes instanceof ArrayBuffer) return new Uint8Array(bytes);
  throw new TypeError(`${what} must be a Uint8Array or an ArrayBuffer, got ${describe(bytes)}`);
}

/** {names, values} from a measurements object; TypeError unless every value is a number. */
export function checkMeasurements(measurements) {
  if (!isPlainObject(measurements))
    throw new TypeError(
      `measurements must be a plain object {name: value} (mm; body_mass in kg), got ${describe(measurements)}`,
    );
  const names = Object.keys(measurements);
  const values = new Float64Array(names.length);
  names.forEach((name, i) => {
    const value = measurements[name];
    if (typeof value !== "number")
      throw new TypeError(
        `measurements.${name} must be a number (${name === "body_mass" ? "kg" : "mm"}), got ${describe(value)}`,
      );
    values[i] = value;
  });
  return { names, values };
}

/** Options with defaults filled in; TypeError for wrong types, BodyfitError for bad values. */
export function checkOptions(options) {
  if (options === undefined) options = {};
  if (!isPlainObject(options))
    throw new TypeError(`estimate options must be an object, got ${describe(options)}`);
  for (const key of Object.keys(options))
    if (!OPTION_NAMES.includes(key))
      throw new TypeError(`unknown estimate option '${key}'; known: ${OPTION_NAMES.join(", ")}`);
  const { stages = "full", explain = true, timeBudgetMs } = options;
  if (typeof stages !== "string")
    throw new TypeError(
      `options.stages must be "linear", "pca" or "full", got ${describe(stages)}`,
    );
  if (typeof explain !== "boolean")
    throw new TypeError(`options.explain must be a boolean, got ${describe(explain)}`);
  if (timeBudgetMs !== undefined) {
    if (typeof timeBudgetMs !== "number")
      throw new TypeError(`options.timeBudgetMs must be a number, got ${describe(timeBudgetMs)}`);
    if (!(timeBudgetMs > 0 && Number.isFinite(timeBudgetMs)))
      throw new BodyfitError(
        "InvalidArgument",
        `options.timeBudgetMs = ${timeBudgetMs} ms must be finite and > 0`,
      );
  }
  return { stages, explain, timeBudgetMs: timeBudgetMs ?? 0 };
}

/** "https://…", "file:…": a string that names its URL scheme (else a path, or a relative URL). */
const hasScheme = (text) => /^[a-z][a-z0-9+.-]*:/i.test(text);

/** TypeError unless `source` is a non-empty string or a URL. */
function checkLocation(source) {
  if (typeof source !== "string" && !(source instanceof URL))
    throw new TypeError(
      `model must be a Uint8Array, an ArrayBuffer, a URL or a string, got ${describe(source)}`,
    );
  if (typeof source === "string" && source.length === 0)
    throw new TypeError("model URL must not be empty");
}

/**
 * A model URL or path as another thread of this page or process reads it with readSource: URLs
 * absolute against this document (a worker's own base is its script), node paths as they are
 * (worker threads share the process's working directory).
 */
export function resolveLocation(source) {
  checkLocation(source);
  if (source instanceof URL) return source.href;
  const base = globalThis.location?.href;
  if (isNode && !hasScheme(source)) return source;
  try {
    return new URL(source, base).href;
  } catch {
    throw new BodyfitError("Io", `model URL '${source}' is not a valid URL`);
  }
}

async function readPath(path) {
  // A computed specifier keeps bundlers (Vite) from trying to resolve node builtins for the web.
  const fsModule = "node:fs/promises";
  const { readFile } = await import(/* @vite-ignore */ fsModule);
  try {
    return new Uint8Array(await readFile(path));
  } catch (e) {
    throw new BodyfitError("Io", `cannot read model '${String(path)}': ${e.code ?? e.message}`);
  }
}

/**
 * A model source as bytes: Uint8Array / ArrayBuffer as they are; a URL or string is fetched
 * (under node, file: URLs and plain paths are read from disk). Unreadable: BodyfitError 'Io'.
 */
export async function readSource(source) {
  if (source instanceof Uint8Array || source instanceof ArrayBuffer)
    return asBytes(source, "model");
  checkLocation(source);
  const isUrlString = typeof source === "string" && hasScheme(source);
  if (isNode) {
    if (source instanceof URL && source.protocol === "file:") return readPath(source);
    if (typeof source === "string" && !isUrlString) return readPath(source);
    if (isUrlString && source.startsWith("file:")) return readPath(new URL(source));
  }
  const base = globalThis.location?.href;
  let url;
  try {
    url = source instanceof URL ? source : new URL(source, base);
  } catch {
    throw new BodyfitError("Io", `model URL '${source}' is not a valid URL`);
  }
  let response;
  try {
    response = await fetch(url);
  } catch (e) {
    throw new BodyfitError("Io", `cannot fetch model ${url.href}: ${e.message}`);
  }
  if (!response.ok)
    throw new BodyfitError("Io", `cannot fetch model ${url.href}: HTTP ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}
