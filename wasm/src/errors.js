// Every failure that comes from data (bad bytes, bad values) is a BodyfitError with a stable
// .code; wrong argument types are TypeError / RangeError, thrown before anything reaches wasm.
// The worker client adds two of its own, which are not core codes: SupersededError (latest wins)
// and WorkerCrashedError (the module crashed and was restarted).

/** The codes of the C++ ErrorCode enum, in order (tests check them against the wasm module). */
export const ERROR_CODES = Object.freeze([
  "Ok",
  "InvalidArgument",
  "MeasurementOutOfRange",
  "ModelFormat",
  "ModelVersion",
  "NoIntersection",
  "OptimizationFailed",
  "Topology",
  "Io",
  "Cancelled",
  "SizeChart",
]);

export class BodyfitError extends Error {
  constructor(code, message) {
    super(message);
    this.name = "BodyfitError";
    this.code = code;
  }
}

export class SupersededError extends Error {
  constructor(message = "superseded by a newer request") {
    super(message);
    this.name = "SupersededError";
    this.code = "Superseded";
  }
}

export class WorkerCrashedError extends Error {
  constructor(message) {
    super(message);
    this.name = "WorkerCrashedError";
    this.code = "WorkerCrashed";
  }
}

/** Returns a raw result's payload, or throws its {code, message} as a BodyfitError. */
export function unwrap(raw) {
  if (raw.code !== "Ok") throw new BodyfitError(raw.code, raw.message);
  return raw;
}

/** An error as it crosses the worker boundary ({name, code?, message}). */
export function errorToData(e) {
  if (e instanceof BodyfitError) return { name: "BodyfitError", code: e.code, message: e.message };
  if (e instanceof TypeError) return { name: "TypeError", message: e.message };
  if (e instanceof RangeError) return { name: "RangeError", message: e.message };
  return { name: "Error", message: String(e?.message ?? e) };
}

/** The inverse of errorToData, in the receiving thread. */
export function errorFromData(data) {
  switch (data.name) {
    case "BodyfitError":
      return new BodyfitError(data.code, data.message);
    case "TypeError":
      return new TypeError(data.message);
    case "RangeError":
      return new RangeError(data.message);
    default:
      return new Error(data.message);
  }
}
