// Argument checks shared by the main-thread API and the worker client: shapes (types) fail here
// as TypeError / RangeError before anything crosses into wasm or a worker; values (names,
// ranges) are the core's to judge and come back as BodyfitError. Also the one test for node.
import { BodyfitError } from "./errors.js";

/** Freezes a parsed JSON value and everything in it (results handed to callers are read-only). */
export function deepFreeze(value) {
  if (value && typeof value === "object") {
    for (const v of Object.values(value)) deepFreeze(v);
    Object.freeze(value);
  }
  return value;
}

export const isNode = typeof process !== "undefined" && !!process.versions?.node;
const OPTION_NAMES = ["stages", "explain", "timeBudgetMs"];

export function describe(value) {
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

/** TypeError unless `source` is a non-empty string or a URL (`what`: "model", "sizing"). */
function checkLocation(source, what = "model") {
  if (typeof source !== "string" && !(source instanceof URL))
    throw new TypeError(
      `${what} must be a Uint8Array, an ArrayBuffer, a URL or a string, got ${describe(source)}`,
    );
  if (typeof source === "string" && source.length === 0)
    throw new TypeError(`${what} URL must not be empty`);
}

/**
 * A model URL or path as another thread of this page or process reads it with readSource: URLs
 * absolute against this document (a worker's own base is its script), node paths as they are
 * (worker threads share the process's working directory).
 */
export function resolveLocation(source, what = "model") {
  checkLocation(source, what);
  if (source instanceof URL) return source.href;
  const base = globalThis.location?.href;
  if (isNode && !hasScheme(source)) return source;
  try {
    return new URL(source, base).href;
  } catch {
    throw new BodyfitError("Io", `${what} URL '${source}' is not a valid URL`);
  }
}

async function readPath(path, what) {
  // A computed specifier keeps bundlers (Vite) from trying to resolve node builtins for the web.
  const fsModule = "node:fs/promises";
  const { readFile } = await import(/* @vite-ignore */ fsModule);
  try {
    return new Uint8Array(await readFile(path));
  } catch (e) {
    throw new BodyfitError("Io", `cannot read ${what} '${String(path)}': ${e.code ?? e.message}`);
  }
}

/**
 * A model source as bytes: Uint8Array / ArrayBuffer as they are; a URL or string is fetched
 * (under node, file: URLs and plain paths are read from disk). Unreadable: BodyfitError 'Io'.
 */
export async function readSource(source, what = "model") {
  if (source instanceof Uint8Array || source instanceof ArrayBuffer) return asBytes(source, what);
  checkLocation(source, what);
  const isUrlString = typeof source === "string" && hasScheme(source);
  if (isNode) {
    if (source instanceof URL && source.protocol === "file:") return readPath(source, what);
    if (typeof source === "string" && !isUrlString) return readPath(source, what);
    if (isUrlString && source.startsWith("file:")) return readPath(new URL(source), what);
  }
  const base = globalThis.location?.href;
  let url;
  try {
    url = source instanceof URL ? source : new URL(source, base);
  } catch {
    throw new BodyfitError("Io", `${what} URL '${source}' is not a valid URL`);
  }
  let response;
  try {
    response = await fetch(url);
  } catch (e) {
    throw new BodyfitError("Io", `cannot fetch ${what} ${url.href}: ${e.message}`);
  }
  if (!response.ok)
    throw new BodyfitError("Io", `cannot fetch ${what} ${url.href}: HTTP ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}

// Size recommendation (sizing.js, worker_client.js).

const RECOMMEND_OPTION_NAMES = ["fit", "inStock", "entrySd", "askNext"];

/** JSON text given as text itself: a string whose first non-blank character opens an object. */
export const isJsonText = (value) => typeof value === "string" && /^\s*\{/.test(value);

/** Bytes or a plain object: what jsonText takes besides text. */
export const isJsonSource = (value) =>
  value instanceof Uint8Array || value instanceof ArrayBuffer || isPlainObject(value);

/**
 * The text of a JSON document given as text, bytes (UTF-8) or a plain object (stringified);
 * TypeError for anything else. `what` names the argument in the message.
 */
export function jsonText(source, what) {
  if (typeof source === "string") return source;
  if (source instanceof Uint8Array || source instanceof ArrayBuffer)
    return new TextDecoder().decode(asBytes(source, what));
  if (isPlainObject(source)) return JSON.stringify(source);
  throw new TypeError(
    `${what} must be JSON text, its bytes or a plain object, got ${describe(source)}`,
  );
}

/** A chart for parseChart: JSON text or the parsed object; TypeError otherwise. */
export function chartText(chart) {
  if (typeof chart !== "string" && !isPlainObject(chart))
    throw new TypeError(
      `chart must be bodyfit-sizechart/1 JSON text or a plain object, got ${describe(chart)}`,
    );
  return jsonText(chart, "chart");
}

/**
 * Recommendation options with defaults filled in ({fit, inStock, entrySd (−1: each
 * measurement's own), askNext}); TypeError for wrong types, BodyfitError for bad values (the fit
 * preference's and in-stock labels' are the core's to judge).
 */
export function checkRecommendOptions(options) {
  if (options === undefined) options = {};
  if (!isPlainObject(options))
    throw new TypeError(`recommend options must be an object, got ${describe(options)}`);
  for (const key of Object.keys(options))
    if (!RECOMMEND_OPTION_NAMES.includes(key))
      throw new TypeError(
        `unknown recommend option '${key}'; known: ${RECOMMEND_OPTION_NAMES.join(", ")}`,
      );
  const { fit = "regular", inStock, entrySd, askNext = true } = options;
  if (typeof fit !== "string")
    throw new TypeError(`options.fit must be "tight", "regular" or "loose", got ${describe(fit)}`);
  if (inStock !== undefined) {
    if (!Array.isArray(inStock))
      throw new TypeError(
        `options.inStock must be an array of size labels, got ${describe(inStock)}`,
      );
    inStock.forEach((label, i) => {
      if (typeof label !== "string")
        throw new TypeError(`options.inStock[${i}] must be a size label, got ${describe(label)}`);
    });
    if (inStock.length === 0)
      throw new BodyfitError(
        "InvalidArgument",
        "options.inStock is empty: list the sizes in stock, or leave it out for every size",
      );
  }
  if (entrySd !== undefined) {
    if (typeof entrySd !== "number")
      throw new TypeError(
        `options.entrySd must be a number (mm; kg for body_mass), got ${describe(entrySd)}`,
      );
    if (!(entrySd >= 0 && Number.isFinite(entrySd)))
      throw new BodyfitError(
        "InvalidArgument",
        `options.entrySd = ${entrySd} must be finite and >= 0 (0: entries are exact)`,
      );
  }
  if (typeof askNext !== "boolean")
    throw new TypeError(`options.askNext must be a boolean, got ${describe(askNext)}`);
  return { fit, inStock: inStock ? [...inStock] : [], entrySd: entrySd ?? -1, askNext };
}
