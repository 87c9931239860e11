// Error codes to words for people. The UI maps codes to text; it never parses messages
// (docs/design.md §3). The message itself is shown only as a detail line.
import { BodyfitError, WorkerCrashedError } from "bodyfit";

export const kErrorText = {
  Io: "The body model could not be downloaded.",
  ModelFormat: "The body model file is damaged or is not a bodyfit model.",
  ModelVersion: "The body model file was made for a different version of bodyfit.",
  WebGL: "WebGL is not available in this browser, so the body cannot be drawn.",
  WorkerCrashed: "The body engine crashed and was restarted. Your measurements are kept.",
  MeasurementOutOfRange: "A measurement is outside the range the model accepts.",
  InvalidArgument: "The model did not accept these measurements.",
  OptimizationFailed: "The model could not find a body for these measurements.",
  NoIntersection: "A measurement could not be taken on the body.",
};
export const kDefaultErrorText = "Something went wrong while computing the body.";

/** The code of anything thrown: BodyfitError codes, 'WorkerCrashed', or 'Unknown'. */
export function errorCode(err) {
  if (err instanceof WorkerCrashedError) return "WorkerCrashed";
  if (err instanceof BodyfitError) return err.code;
  return err?.code ?? "Unknown";
}
