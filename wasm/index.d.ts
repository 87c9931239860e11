/**
 * bodyfit: a 3D human body from tape measurements. Typed entry of the `bodyfit` package.
 *
 * All lengths are millimetres (body_mass is in kilograms); positions are xyz triples with y up,
 * feet on y = 0, +z forward. Every array a call returns is a copy the caller owns (never a view
 * into wasm memory); only a loaded model holds wasm memory, released by `dispose()`.
 *
 * Errors: data errors (bad bytes, bad values) are `BodyfitError` with a stable `.code` and a
 * message naming the field and its allowed range; wrong argument shapes (not a number, not an
 * object, wrong array type) are `TypeError` / `RangeError`, thrown before anything reaches wasm.
 *
 * ```js
 * import { createBodyfit, BodyfitError } from "bodyfit";
 * const bodyfit = await createBodyfit();
 * const model = await bodyfit.loadModel(new URL("female.bfmodel", import.meta.url));
 * const r = model.estimate({ stature: 1700, waist_circumference: 820 }, { stages: "full" });
 * geometry.setAttribute("position", new THREE.BufferAttribute(r.positions, 3));
 * geometry.setAttribute("normal", new THREE.BufferAttribute(r.normals, 3));
 * geometry.setIndex(new THREE.BufferAttribute(r.indices, 1));
 * model.dispose();
 * ```
 */

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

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

/**
 * A failure caused by data: bad bytes or values. The message names the field and range, e.g.
 * `stature = 3000.0 mm is outside its plausible range [986.0, 2690.0] mm`. Map `.code` to UI
 * text; never parse the message.
 *   InvalidArgument        unknown measurement name, empty measurement set, bad option value,
 *                          a disposed model
 *   MeasurementOutOfRange  a value that is not finite or outside its plausible range
 *   ModelFormat            truncated, corrupt or foreign model / mesh bytes
 *   ModelVersion           bytes of a format version this build does not read
 *   Io                     a model URL or path that could not be read (missing file, HTTP 404)
 */
export declare class BodyfitError extends Error {
  readonly name: "BodyfitError";
  readonly code: BodyfitErrorCode;
  constructor(code: BodyfitErrorCode, message: string);
}

/**
 * The worker client's "latest wins" rejection: an estimate that had not started yet when a newer
 * estimate for the same model was requested. Not a failure; callers usually ignore it
 * (`if (e instanceof SupersededError) return;`).
 */
export declare class SupersededError extends Error {
  readonly name: "SupersededError";
  readonly code: "Superseded";
  constructor(message?: string);
}

/**
 * The worker's wasm module crashed (a `WebAssembly.RuntimeError`, e.g. out of memory) while
 * running this request. The client has already restarted the worker and reloaded every live
 * model; later requests work again. The crashed request is not retried.
 */
export declare class WorkerCrashedError extends Error {
  readonly name: "WorkerCrashedError";
  readonly code: "WorkerCrashed";
  constructor(message: string);
}

// ---------------------------------------------------------------------------------------------
// Data types
// ---------------------------------------------------------------------------------------------

/** The 24 measurements of the default models, in model order (ISO 8559-1 / ANSUR II names). */
export type MeasurementName =
  | "stature"
  | "cervicale_height"
  | "waist_height"
  | "crotch_height"
  | "knee_height"
  | "shoulder_breadth"
  | "hip_breadth"
  | "upper_arm_length"
  | "forearm_length"
  | "arm_length"
  | "back_waist_length"
  | "crotch_length"
  | "head_circumference"
  | "neck_circumference"
  | "shoulder_circumference"
  | "chest_circumference"
  | "waist_circumference"
  | "hip_circumference"
  | "thigh_circumference"
  | "calf_circumference"
  | "ankle_circumference"
  | "upper_arm_circumference"
  | "wrist_circumference"
  | "body_mass";

/** Measurement values by name: mm, body_mass in kg. Any subset of the model's names (≥ 1). */
export type Measurements = { readonly [name: string]: number };

/**
 * How a measurement is taken (docs/method.md §3):
 *   height     landmark height above the floor (the lowest vertex of the body)
 *   euclidean  straight distance between two landmarks
 *   geodesic   length of a fixed surface path (over the skin)
 *   girth      tape around the body: convex-hull perimeter of a plane cut
 *   volume     mesh volume × density (body_mass, kg)
 */
export type MeasurementKind = "height" | "euclidean" | "geodesic" | "girth" | "volume";

/**
 * What the estimate does:
 *   linear  the conditional Gaussian of the model given the measurements (sub-millisecond)
 *   pca     + stage 1: L-BFGS on the PCA weights so the body meets the given measurements
 *   full    + stage 2: per-vertex refinement beyond what the model spans (the default)
 */
export type EstimateStages = "linear" | "pca" | "full";

/** A measurement as a model defines it: what a UI needs to label, range and explain it. */
export interface MeasurementInfo {
  /** Stable API name, e.g. "waist_circumference". */
  readonly name: string;
  /** Position in `measurementNames`. */
  readonly index: number;
  readonly kind: MeasurementKind;
  /** The definition in plain words, e.g. "horizontal girth at the natural waist". */
  readonly description: string;
  /** "kg" for body_mass, else "mm". */
  readonly unit: "mm" | "kg";
  /** ISO 20685-1 allowance (unit as above): an achieved value within it counts as met. */
  readonly allowance: number;
  /** Mean of the model's training population (unit as above). */
  readonly populationMean: number;
  /** Standard deviation of the model's training population (unit as above). */
  readonly populationSd: number;
  /** Plausible range `estimate` accepts (inclusive); values outside are MeasurementOutOfRange. */
  readonly min: number;
  readonly max: number;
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

/** A body mesh with area-weighted unit vertex normals (xyz per vertex). */
export interface BodyMesh extends MeshArrays {
  normals: Float32Array;
}

/** The geometry a measurement used on the estimated body, for overlays. */
export interface MeasurementExplain {
  readonly name: string;
  readonly kind: MeasurementKind;
  /** The value measured on this body (mm; kg for body_mass). */
  readonly value: number;
  /**
   * xyz triples (mm). girth: the tape's convex-hull points in order (a closed loop);
   * geodesic: the surface path polyline; height: the landmark, then its foot on the floor;
   * euclidean: the two landmarks; volume: empty.
   */
  readonly points: Float32Array;
  /** True for girths: join the last point to the first. */
  readonly closed: boolean;
  /** The cutting plane of a girth (origin and unit normal, mm); null for other kinds. */
  readonly plane: {
    readonly origin: [number, number, number];
    readonly normal: [number, number, number];
  } | null;
}

/** Milliseconds spent in each step of one estimate (0 for a step that did not run). */
export interface EstimateTimings {
  linear: number;
  pca: number;
  full: number;
  /** Measuring the result (achieved values). */
  measure: number;
  /**
   * One-time work of the model, done by its first full estimate and not counted in `full`
   * (factoring the refinement's smoothness prior); 0 afterwards.
   */
  prepare: number;
  /** Computing explain geometry and normals. */
  explain: number;
  /** The whole estimate call as the caller sees it (in the thread that ran it). */
  total: number;
}

/** A prediction for a measurement that was not given: conditional mean ± SD (its unit). */
export interface Prediction {
  mean: number;
  sd: number;
}

export interface EstimateOptions {
  /** Default "full". */
  stages?: EstimateStages;
  /** Fill `explain` (default true); false saves a measuring pass (≈ 1 ms). */
  explain?: boolean;
  /**
   * Stop refining after about this many milliseconds (> 0; default: no budget). The result is
   * then usually `converged: false`, with a warning per measurement that was not met.
   */
  timeBudgetMs?: number;
}

/** One estimated body. Every array is the caller's own copy. */
export interface EstimateResult extends BodyMesh {
  stages: EstimateStages;
  /** The measurements given (mm / kg), as the estimate used them. */
  requested: Record<string, number>;
  /** Every measurement, measured on the resulting body. */
  achieved: Record<string, number>;
  /** Every measurement that was not given: the model's conditional mean ± SD. */
  predicted: Record<string, Prediction>;
  /** Geometry of every measurement on the resulting body (empty when `explain: false`). */
  explain: Record<string, MeasurementExplain>;
  timings: EstimateTimings;
  /** Plain-language notes, e.g. one per requested measurement that could not be met. */
  warnings: string[];
  /** Every requested measurement is within its allowance. */
  converged: boolean;
  iterations: { pca: number; full: number };
}

/** What a loaded model is: the same fields on a main-thread model and a worker model. */
export interface ModelInfo {
  /** "female" / "male" from the model's provenance, null when the model does not say. */
  readonly sex: "female" | "male" | null;
  /** The model's measurement names, in order (24 for the default models). */
  readonly measurementNames: readonly string[];
  /** One entry per measurement, in the same order. */
  readonly measurements: readonly MeasurementInfo[];
  readonly vertexCount: number;
  readonly triangleCount: number;
  /** The template's triangles (same for every body of this model); a copy the caller owns. */
  readonly faces: Uint32Array;
  /** PCA components. */
  readonly components: number;
  /** The population mean body. */
  readonly meanBody: BodyMesh;
}

/** A model loaded in this thread. Holds wasm memory until `dispose()`. */
export interface BodyfitModel extends ModelInfo {
  /**
   * A body from any non-empty subset of the measurements. Throws:
   *   TypeError              measurements not a plain object, a value not a number, options not
   *                          an object, stages not a string, explain not a boolean
   *   BodyfitError           InvalidArgument (unknown name — the message lists the valid ones;
   *                          empty object; unknown stages; timeBudgetMs ≤ 0; disposed model),
   *                          MeasurementOutOfRange (NaN, ±Infinity, ≤ 0 or outside [min, max];
   *                          the message names the measurement and the range)
   */
  estimate(measurements: Measurements, options?: EstimateOptions): EstimateResult;
  /** Releases the model's wasm memory; later calls throw BodyfitError 'InvalidArgument'. */
  dispose(): void;
  readonly disposed: boolean;
}

/** Where a model comes from: its bytes, or a URL / path (fetched; read from disk under node). */
export type ModelSource = ArrayBuffer | Uint8Array | string | URL;

/** Diagnostic memory figures of a module instance. */
export interface MemoryStats {
  /** Size of the wasm linear memory (it only grows). */
  heapBytes: number;
  /** Bytes currently allocated by malloc inside it (flat over repeated estimates). */
  allocatedBytes: number;
}

/** A loaded wasm module instance. */
export interface Bodyfit {
  /** The module's version string. */
  readonly version: string;
  /**
   * Loads a shape model (.bfmodel). Rejects with BodyfitError 'ModelFormat' / 'ModelVersion'
   * (bad bytes), 'Io' (a URL or path that cannot be read), TypeError for another argument type.
   */
  loadModel(source: ModelSource): Promise<BodyfitModel>;
  /** loadModel for bytes already in hand, synchronously; throws as loadModel rejects. */
  loadModelBytes(bytes: Uint8Array | ArrayBuffer): BodyfitModel;
  /**
   * Decodes bodyfit's binary mesh (.bfm). Throws BodyfitError 'ModelFormat' / 'ModelVersion' on
   * truncated, corrupt or foreign bytes, TypeError when `bytes` is not a Uint8Array/ArrayBuffer.
   */
  decodeMesh(bytes: Uint8Array | ArrayBuffer): MeshArrays;
  /** The error code names the wasm module itself reports, in enum order. */
  errorCodes(): string[];
  /** Memory figures, for leak checks. */
  memory(): MemoryStats;
}

export interface CreateBodyfitOptions {
  /** Where to fetch the .wasm from (browsers, workers); default: beside the module. */
  wasmUrl?: string | URL;
  /** The .wasm bytes themselves; takes precedence over wasmUrl. */
  wasmBinary?: Uint8Array | ArrayBuffer;
}

/** Loads the module; without options the instance is memoised and shared. */
export declare function createBodyfit(options?: CreateBodyfitOptions): Promise<Bodyfit>;

// ---------------------------------------------------------------------------------------------
// Worker: the same API off the main thread
// ---------------------------------------------------------------------------------------------

/** A model loaded in a worker: the same fields as BodyfitModel; estimates are asynchronous. */
export interface WorkerModel extends ModelInfo {
  /**
   * Latest wins, per model: at most one estimate runs at a time; an estimate that has not
   * started yet is superseded by a newer one for the same model, and its promise rejects with
   * SupersededError. An estimate already running completes and resolves (results arrive in
   * request order). Rejects as BodyfitModel.estimate throws (TypeError / BodyfitError), or with
   * WorkerCrashedError when the module crashed on it.
   */
  estimate(measurements: Measurements, options?: EstimateOptions): Promise<EstimateResult>;
  /** Frees the model in the worker; pending estimates reject with SupersededError. */
  dispose(): void;
  readonly disposed: boolean;
}

/** The main-thread handle of a worker running the bodyfit module. */
export interface BodyfitWorker {
  /** The module's version string (as the worker reports it). */
  readonly version: string;
  /**
   * Loads a model in the worker. Bytes are copied and sent; a URL (relative to this document) or
   * a node path is fetched by the worker, or taken from its `preload`, and its bytes come back.
   * The client keeps the bytes so a restarted worker can reload the model.
   */
  loadModel(source: ModelSource): Promise<WorkerModel>;
  /** How many times the worker was restarted after a crash. */
  readonly restarts: number;
  /** Called after each restart (the models are loaded again by then). */
  onrestart: ((restarts: number) => void) | null;
  /** Terminates the worker; pending requests reject with SupersededError. */
  dispose(): void;
}

/**
 * What the client needs of a worker: a DOM Worker fits as it is (hence the loose types), a
 * node:worker_threads one is wrapped. The client posts WorkerRequest messages (with their
 * ArrayBuffers in the transfer list), reads `event.data` as a WorkerResponse in `onmessage`, and
 * treats `onerror` (`event.message`) as a crash.
 */
export interface WorkerLike {
  postMessage(message: any, transfer?: any[]): void;
  terminate(): void;
  onmessage: ((event: any) => any) | null;
  onerror: ((event: any) => any) | null;
}

export interface CreateBodyfitWorkerOptions {
  /** Passed to createBodyfit inside the worker (where to fetch the .wasm from). */
  wasmUrl?: string | URL;
  /**
   * The worker script (the `bodyfit/worker` export); default: the package's own
   * `new Worker(new URL("./worker.js", import.meta.url), { type: "module" })`, which Vite and
   * other bundlers resolve. Under node a node:worker_threads Worker runs it.
   */
  workerUrl?: string | URL;
  /** Builds the worker yourself (takes precedence over workerUrl). */
  createWorker?: () => WorkerLike;
  /**
   * Model URLs the worker starts downloading at once, beside its wasm, and loads as soon as the
   * module is up, before this thread asks: a later loadModel of the same URL (once each) gets
   * that model. A failed preload is reported by that loadModel. Each holds the model's memory
   * in the worker until then.
   */
  preload?: (string | URL)[];
}

/** Starts a worker and resolves once its wasm module is loaded. */
export declare function createBodyfitWorker(
  options?: CreateBodyfitWorkerOptions,
): Promise<BodyfitWorker>;

// ---------------------------------------------------------------------------------------------
// Worker message protocol (what `bodyfit/worker` understands). Every request carries an `id`;
// the worker answers each with exactly one response of the same `id`, in request order.
// ---------------------------------------------------------------------------------------------

/** An error as it crosses the worker boundary. */
export interface WorkerErrorData {
  name: "BodyfitError" | "TypeError" | "RangeError" | "Error";
  /** Set when name is "BodyfitError". */
  code?: BodyfitErrorCode;
  message: string;
}

export type WorkerRequest =
  /** Loads the wasm module (first message), and then the `preload` models (absolute URLs). */
  | { type: "init"; id: number; wasmUrl?: string; preload?: string[] }
  /** Loads a model under a client-chosen id from its bytes, or from an absolute URL / path. */
  | { type: "loadModel"; id: number; modelId: number; bytes: ArrayBuffer }
  | { type: "loadModel"; id: number; modelId: number; url: string }
  | {
      type: "estimate";
      id: number;
      modelId: number;
      measurements: Measurements;
      options: EstimateOptions;
    }
  | { type: "disposeModel"; id: number; modelId: number }
  /** Test hook: makes the wasm module trap (a WebAssembly.RuntimeError). */
  | { type: "crashForTesting"; id: number };

export type WorkerResponse =
  | { type: "ready"; id: number; version: string }
  /** `bytes`: the file, when the request gave a URL. */
  | { type: "model"; id: number; modelId: number; info: ModelInfo; bytes?: ArrayBuffer }
  | { type: "result"; id: number; result: EstimateResult }
  | { type: "disposed"; id: number }
  | { type: "error"; id: number; error: WorkerErrorData }
  /** The module hit a WebAssembly.RuntimeError; the worker must be replaced. */
  | { type: "crashed"; id: number; message: string };
