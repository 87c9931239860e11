/**
 * bodyfit: a 3D human body from tape measurements. Typed entry of the `bodyfit` package.
 * All lengths are millimetres; positions are xyz triples with y up, feet on y = 0.
 */

/** Stable error codes, as the C++ core names them (tests check this list against the module). */
export type BodyfitErrorCode =
  | "InvalidArgument"
  | "MeasurementOutOfRange"
  | "ModelFormat"
  | "ModelVersion"
  | "NoIntersection"
  | "OptimizationFailed"
  | "Topology"
  | "Io"
  | "Cancelled";

/** Every code including 'Ok', in the C++ enum's order. */
export declare const ERROR_CODES: readonly ("Ok" | BodyfitErrorCode)[];

/** A failure caused by data: bad bytes or values. The message names the field and range. */
export declare class BodyfitError extends Error {
  readonly name: "BodyfitError";
  readonly code: BodyfitErrorCode;
  constructor(code: BodyfitErrorCode, message: string);
}

/** A triangle mesh ready for a three.js BufferGeometry. */
export interface MeshArrays {
  /** xyz per vertex, millimetres. */
  positions: Float32Array;
  /** Three vertex indices per triangle, counter-clockwise seen from outside. */
  indices: Uint32Array;
  vertexCount: number;
  triangleCount: number;
}

export interface Bodyfit {
  /** The module's version string. */
  readonly version: string;
  /**
   * Decodes bodyfit's binary mesh (.bfm). Throws BodyfitError 'ModelFormat' / 'ModelVersion' on
   * truncated, corrupt or foreign bytes, TypeError when `bytes` is not a Uint8Array/ArrayBuffer.
   */
  decodeMesh(bytes: Uint8Array | ArrayBuffer): MeshArrays;
  /** The error code names the wasm module itself reports, in enum order. */
  errorCodes(): string[];
}

export interface CreateBodyfitOptions {
  /** Where to fetch the .wasm from (browsers, workers); default: beside the module. */
  wasmUrl?: string | URL;
  /** The .wasm bytes themselves; takes precedence over wasmUrl. */
  wasmBinary?: Uint8Array | ArrayBuffer;
}

/** Loads the module; without options the instance is memoised and shared. */
export declare function createBodyfit(options?: CreateBodyfitOptions): Promise<Bodyfit>;
