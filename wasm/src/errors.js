// Every failure that comes from data (bad bytes, bad values) is a BodyfitError with a stable
// .code; wrong argument types are TypeError / RangeError, thrown before anything reaches wasm.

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
]);

export class BodyfitError extends Error {
  constructor(code, message) {
    super(message);
    this.name = "BodyfitError";
    this.code = code;
  }
}

/** Returns a raw result's payload, or throws its {code, message} as a BodyfitError. */
export function unwrap(raw) {
  if (raw.code !== "Ok") throw new BodyfitError(raw.code, raw.message);
  return raw;
}
