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
  | "Cancelled"
  | "SizeChart";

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
 *   SizeChart              a size chart that is malformed or inconsistent; the message names the
 *                          exact field, e.g. `sizes[2].body.chest_circumference: interval
 *                          [92, 88] is reversed`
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

/**
 * The avatar skeleton a model may carry (docs/rigging.md): bones named after VRM 1.0's humanoid
 * bones, parents first; the bind pose is the rest (A-) pose with identity bone rotations, each
 * bone at its joint.
 */
export interface Rig {
  /** VRM humanoid bone names ("hips", "leftUpperArm", ...), parents before children. */
  readonly bones: readonly string[];
  /** Index of each bone's parent, -1 for the root ("hips"). */
  readonly parents: readonly number[];
  /** 4 bone indices per vertex. */
  readonly skinJoints: Uint8Array;
  /** 4 weights per vertex in 1/255, each vertex's summing to 255. */
  readonly skinWeights: Uint8Array;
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
  /** The rig's joints on this body, xyz per bone of `model.rig` (mm); null without a rig. */
  joints: Float32Array | null;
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
  /** The population mean body, with its joints (null when the model has no rig). */
  readonly meanBody: BodyMesh & { joints: Float32Array | null };
  /** The skeleton and skin weights, or null for a model file without a rig. */
  readonly rig: Rig | null;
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
  /**
   * The rig's joints (xyz per bone, mm) of any body of this model's topology. Throws
   * BodyfitError 'InvalidArgument' when positions is not 3 × vertexCount floats, the model has
   * no rig, or it is disposed.
   */
  joints(positions: Float32Array): Float32Array;
  /**
   * The model's sizing model (its measurement block, definitions, plausible ranges, default entry
   * noise), for size recommendations without the mesh. A separate object with its own memory:
   * dispose it too (it outlives the model). Throws BodyfitError 'InvalidArgument' on a disposed
   * model or one whose provenance names no sex.
   */
  sizing(): Sizing;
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
   * The model a prefix of a packed model file holds (its first bytes, e.g. of a download still
   * arriving): the mean and the leading components that have arrived, whose linear bodies are the
   * whole model's without the rest. Null while the prefix holds no component yet; bad bytes throw
   * as loadModelBytes does. `fileBytes`: the whole file's size.
   */
  loadModelPrefix(
    bytes: Uint8Array | ArrayBuffer,
  ): { model: BodyfitModel; fileBytes: number } | null;
  /**
   * Loads a sizing model (`bodyfit-sizing/1`, a few KB: what a size recommendation needs, no
   * mesh). A string whose first non-blank character is `{` is the JSON text itself; any other
   * string or a URL is fetched (read from disk under node); bytes are the file's UTF-8; a plain
   * object is the parsed file. Rejects with BodyfitError 'ModelFormat' (the message names the
   * field), 'Io', TypeError for another argument type.
   */
  loadSizing(source: SizingSource): Promise<Sizing>;
  /** loadSizing for text, bytes or an object in hand, synchronously. */
  loadSizingJson(source: string | Uint8Array | ArrayBuffer | object): Sizing;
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
// Size recommendation: which size of a garment fits, from any subset of measurements
// ---------------------------------------------------------------------------------------------

/** Where a sizing model comes from: a URL / path, the JSON text, its bytes or the parsed file. */
export type SizingSource = string | URL | Uint8Array | ArrayBuffer | object;

/** A measurement as a sizing model knows it: what a size widget needs to build its form. */
export interface SizingMeasurement {
  readonly name: string;
  /** "kg" for body_mass, else "mm". */
  readonly unit: "mm" | "kg";
  /** Where the tape goes, in words. */
  readonly description: string;
  /** Plausible range (inclusive); values outside are MeasurementOutOfRange. */
  readonly min: number;
  readonly max: number;
  /** SD of a shopper's own measurement of it (unit as above), the default entry noise. */
  readonly entrySd: number;
  /** A shopper can take it alone with a tape: a candidate of `askNext`. */
  readonly askable: boolean;
  /** Mean and SD of the population (unit as above). */
  readonly populationMean: number;
  readonly populationSd: number;
}

/** What a sizing model is: the same fields on a main-thread and a worker sizing model. */
export interface SizingInfo {
  /** The sex the model describes; a chart for the other sex is InvalidArgument. */
  readonly sex: string;
  /** The catalogue's names, in model order. */
  readonly measurementNames: readonly string[];
  /** One entry per measurement, in the same order. */
  readonly measurements: readonly SizingMeasurement[];
  /** Where the model came from (the file's provenance object). */
  readonly provenance: { readonly [key: string]: unknown };
}

/** A body interval in mm; null for an open end ("and above"). */
export interface SizeInterval {
  readonly lo: number | null;
  readonly hi: number | null;
}

/**
 * A chart as the engine read it (`bodyfit-sizechart/1` normalised: mm, defaults filled in); see
 * docs/size-charts.md for the file format.
 */
export interface SizeChartInfo {
  readonly name: string;
  readonly garment: string;
  readonly sex: "female" | "male" | "unisex";
  /** schema.org sizeSystem, e.g. "EU", "ISO 8559-2" ("" when the chart does not say). */
  readonly sizeSystem: string;
  /** Merchant Center size_type: regular, petite, plus, tall, big, maternity. */
  readonly sizeGroup: string;
  /** The unit the chart was written in; every number here is mm. */
  readonly unit: "mm" | "cm" | "in";
  /** The primary dimension's measurement. */
  readonly primary: string;
  readonly dimensions: readonly {
    readonly measurement: string;
    readonly role: "primary" | "secondary";
    readonly weight: number;
    readonly definitionNote: string;
  }[];
  /** Smallest first. */
  readonly sizes: readonly {
    readonly label: string;
    /** The body interval per dimension it constrains (mm). */
    readonly body: { readonly [measurement: string]: SizeInterval };
    /** Finished garment measurements (mm), where the chart gives them. */
    readonly garment: { readonly [measurement: string]: number };
    /** Share the fabric stretches (widens the upper ends). */
    readonly stretch: number;
  }[];
}

/** A chart parsed in this thread. Holds wasm memory until `dispose()`. */
export interface SizeChart {
  readonly info: SizeChartInfo;
  /** Releases its memory; recommending with it then throws BodyfitError 'InvalidArgument'. */
  dispose(): void;
  readonly disposed: boolean;
}

/** How a shopper likes it: tight takes the same body a size down, loose a size up. */
export type FitPreference = "tight" | "regular" | "loose";

export interface RecommendOptions {
  /** Default "regular"; another string is BodyfitError 'InvalidArgument'. */
  fit?: FitPreference;
  /**
   * The labels that may be recommended (default every size); a label not in the chart or an
   * empty array is BodyfitError 'InvalidArgument'. The other sizes still get zone verdicts.
   */
  inStock?: readonly string[];
  /**
   * Entry noise for every entered value (mm; kg for body_mass), finite and ≥ 0 (0: exact);
   * default each measurement's own `entrySd`.
   */
  entrySd?: number;
  /** Rank the unentered askable measurements by how much they would help (default true). */
  askNext?: boolean;
}

/** Five levels, snug to roomy, of how a zone of a size fits the predicted body. */
export type FitLevel = "tight" | "slightly_tight" | "good" | "slightly_loose" | "loose";

/** How one chart dimension of one size fits. */
export interface ZoneFit {
  readonly measurement: string;
  /** The shopper entered it (else it is predicted from what was entered). */
  readonly entered: boolean;
  /** Posterior mean and SD of the body measurement (mm). */
  readonly predicted: number;
  readonly sd: number;
  /** The size's interval after the fit preference and stretch (mm). */
  readonly interval: SizeInterval;
  /** P(the body measurement lies inside the interval). */
  readonly insideProbability: number;
  readonly level: FitLevel;
  /** Garment − predicted body (mm), when the chart gives the garment measurement; else null. */
  readonly ease: number | null;
}

export interface SizeFit {
  readonly label: string;
  /** P(this is the best-fitting in-stock size); over all sizes they sum to 1. */
  readonly probability: number;
  readonly inStock: boolean;
  /** One per chart dimension, in the chart's order. */
  readonly zones: readonly ZoneFit[];
}

/**
 * One size recommendation: the JSON the native `bodyfit size` prints, parsed (numbers rounded to
 * 0.01 mm, probabilities to 1e-4). Deterministic: the same input gives the same result, natively
 * and in wasm.
 */
export interface SizeRecommendation {
  /** The in-stock size with the highest probability. */
  readonly best: string;
  /** The second highest with a probability > 0, or null. */
  readonly runnerUp: string | null;
  /** The runner-up has at least half the best's probability: "between best and runnerUp". */
  readonly between: boolean;
  /** The zone that most favours the runner-up, or null without a runner-up. */
  readonly decidingZone: string | null;
  /** The predicted primary measurement lies clearly beyond the chart; null when a size fits. */
  readonly noSizeFits: {
    readonly end: "above_largest" | "below_smallest";
    readonly zone: string;
    readonly byMm: number;
  } | null;
  /** Every size, in chart order. */
  readonly sizes: readonly SizeFit[];
  /**
   * The unentered measurements that would most raise the top size's probability, best first (at
   * most 3; empty with `askNext: false`).
   */
  readonly askNext: readonly {
    readonly measurement: string;
    readonly expectedTopProbability: number;
  }[];
  /** The posterior of every catalogue measurement (mm; kg for body_mass). */
  readonly posterior: { readonly [measurement: string]: Prediction };
}

/** A sizing model loaded in this thread. Holds wasm memory until `dispose()`. */
export interface Sizing extends SizingInfo {
  /**
   * Parses and checks a `bodyfit-sizechart/1` chart against this model's catalogue. Throws
   * BodyfitError 'SizeChart' naming the exact field (reversed or overlapping intervals, an
   * unknown measurement, no primary, duplicate labels, a wrong unit…), TypeError when `chart` is
   * neither a string nor a plain object.
   */
  parseChart(chart: string | object): SizeChart;
  /**
   * Which size fits, from any subset of the measurements (mm; body_mass kg; may be empty).
   * Throws TypeError (a chart that is not a SizeChart, measurements not an object of numbers,
   * options of the wrong types), BodyfitError InvalidArgument (unknown measurement, fit or
   * in-stock label, a chart for the other sex, a disposed sizing model or chart),
   * MeasurementOutOfRange (a value outside its plausible range or not finite; the message names
   * the measurement and the range).
   */
  recommend(
    chart: SizeChart,
    measurements: Measurements,
    options?: RecommendOptions,
  ): SizeRecommendation;
  /** The `bodyfit-sizing/1` text of this model (loadSizing reads it back to an equal model). */
  toJson(): string;
  /** Releases its memory; later calls throw BodyfitError 'InvalidArgument'. */
  dispose(): void;
  readonly disposed: boolean;
}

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
  /** The model's sizing model, in the worker (as BodyfitModel.sizing). */
  sizing(): Promise<WorkerSizing>;
  /** Frees the model in the worker; pending estimates reject with SupersededError. */
  dispose(): void;
  readonly disposed: boolean;
}

/** A chart parsed in a worker (its info is a copy in this thread). */
export interface WorkerSizeChart {
  readonly info: SizeChartInfo;
  /** Frees it in the worker; a recommendation waiting for it rejects with SupersededError. */
  dispose(): void;
  readonly disposed: boolean;
}

/** A sizing model loaded in a worker: the same fields as Sizing; calls are asynchronous. */
export interface WorkerSizing extends SizingInfo {
  /** Rejects as Sizing.parseChart throws. */
  parseChart(chart: string | object): Promise<WorkerSizeChart>;
  /**
   * Latest wins, per sizing model (as WorkerModel.estimate): a recommendation not started yet is
   * superseded by a newer one and rejects with SupersededError. Rejects as Sizing.recommend
   * throws; the chart must be one of this worker.
   */
  recommend(
    chart: WorkerSizeChart,
    measurements: Measurements,
    options?: RecommendOptions,
  ): Promise<SizeRecommendation>;
  /** The `bodyfit-sizing/1` text (kept in this thread: no round trip). */
  toJson(): string;
  /** Frees it in the worker; a pending recommendation rejects with SupersededError. */
  dispose(): void;
  readonly disposed: boolean;
}

/** The main-thread handle of a worker running the bodyfit module. */
/** How a progressive load is going (WorkerLoadOptions.onProgress). */
export interface ModelProgress {
  /** Bytes of the file that have arrived (null when unknown). */
  loaded: number | null;
  /** The file's size, once its header has arrived (else null). */
  total: number | null;
  /**
   * Once, for a packed file: a model of its leading components, usable at once (its estimates'
   * linear bodies are the whole model's without the rest). Do not dispose it; the promise's
   * model replaces it in the worker.
   */
  preview?: WorkerModel;
}

export interface WorkerLoadOptions {
  /** Given for a URL: the model loads progressively and this is called as it arrives. */
  onProgress?: (progress: ModelProgress) => void;
}

export interface BodyfitWorker {
  /** The module's version string (as the worker reports it). */
  readonly version: string;
  /**
   * Loads a model in the worker. Bytes are copied and sent; a URL (relative to this document) or
   * a node path is fetched by the worker, or taken from its `preload`, and its bytes come back.
   * The client keeps the bytes so a restarted worker can reload the model.
   */
  loadModel(source: ModelSource, options?: WorkerLoadOptions): Promise<WorkerModel>;
  /**
   * Loads a sizing model in the worker (sources as Bodyfit.loadSizing; a URL or path is read by
   * the worker). The client keeps its text so a restarted worker can load it again, and its
   * charts.
   */
  loadSizing(source: SizingSource): Promise<WorkerSizing>;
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
  | { type: "loadModel"; id: number; modelId: number; url: string; progressive?: boolean }
  | {
      type: "estimate";
      id: number;
      modelId: number;
      measurements: Measurements;
      options: EstimateOptions;
    }
  | { type: "disposeModel"; id: number; modelId: number }
  /** Loads a sizing model under a client-chosen id from its text, or an absolute URL / path. */
  | { type: "loadSizing"; id: number; sizingId: number; text: string }
  | { type: "loadSizing"; id: number; sizingId: number; url: string }
  /** The sizing model of a loaded mesh model. */
  | { type: "modelSizing"; id: number; sizingId: number; modelId: number }
  /**
   * Parses a chart against a sizing model; `sizingJson` (a restart's) parses it with that text
   * when the sizing model is no longer loaded.
   */
  | {
      type: "parseChart";
      id: number;
      sizingId: number;
      chartId: number;
      text: string;
      sizingJson?: string;
    }
  | {
      type: "recommend";
      id: number;
      sizingId: number;
      chartId: number;
      measurements: Measurements;
      options: RecommendOptions;
    }
  | { type: "disposeSizing"; id: number; sizingId: number }
  | { type: "disposeChart"; id: number; chartId: number }
  /** Test hook: makes the wasm module trap (a WebAssembly.RuntimeError). */
  | { type: "crashForTesting"; id: number };

export type WorkerResponse =
  | { type: "ready"; id: number; version: string }
  /** `bytes`: the file, when the request gave a URL. */
  | { type: "model"; id: number; modelId: number; info: ModelInfo; bytes?: ArrayBuffer }
  | { type: "result"; id: number; result: EstimateResult | SizeRecommendation }
  /** A progressive load's progress (before its "model" response). */
  | { type: "progress"; id: number; modelId: number; loaded: number; total: number | null }
  /** A progressive load's preview: the model of the file's leading components, under modelId. */
  | { type: "preview"; id: number; modelId: number; info: ModelInfo; fileBytes: number }
  /** `json`: the sizing model's bodyfit-sizing/1 text, which the client keeps for restarts. */
  | { type: "sizing"; id: number; sizingId: number; info: SizingInfo; json: string }
  | { type: "chart"; id: number; chartId: number; info: SizeChartInfo }
  | { type: "disposed"; id: number }
  | { type: "error"; id: number; error: WorkerErrorData }
  /** The module hit a WebAssembly.RuntimeError; the worker must be replaced. */
  | { type: "crashed"; id: number; message: string };

// ---------------------------------------------------------------------------------------------
// <bodyfit-size-advisor> (import "bodyfit/size-advisor"; docs/size-advisor.md)
// ---------------------------------------------------------------------------------------------

/** How sure the advisor is, in words: P(best) ≥ 0.75 high, ≥ 0.45 medium, else low. */
export type SizeAdvisorConfidence = "high" | "medium" | "low";

/** `ready`: the engine and the chart are loaded and the questions are on screen. */
export interface SizeAdvisorReadyDetail {
  /** The `chart` attribute as given. */
  chart: string;
  chartName: string;
  garment: string;
  /** The sizing model used: the chart's sex, or the shopper's choice for a unisex chart. */
  sex: "female" | "male";
  /** Every size of the chart, smallest first. */
  sizes: string[];
  /** The sizes that may be recommended (`in-stock`, or every size). */
  inStock: string[];
}

/**
 * `recommend`: a recommendation is on screen. Sizes and verdicts only: no event carries a body
 * measurement, so nothing the shopper typed leaves the element.
 */
export interface SizeAdvisorRecommendDetail {
  size: string;
  probability: number;
  confidence: SizeAdvisorConfidence;
  /** The runner-up, or null. */
  alternative: string | null;
  alternativeProbability: number;
  /** "Between size and alternative". */
  between: boolean;
  decidingZone: string | null;
  noSizeFits: { end: "above_largest" | "below_smallest"; zone: string } | null;
  /** The recommended size's verdict per chart zone. */
  zones: { measurement: string; level: FitLevel; entered: boolean }[];
  sizes: { label: string; probability: number; inStock: boolean }[];
  fit: FitPreference;
  /** How many ask-next questions the shopper answered or skipped (0–3). */
  questionsAsked: number;
}

/** `select`: the shopper chose a size button; `add-to-cart`: pressed "Add … to cart". */
export interface SizeAdvisorSizeDetail {
  size: string;
  /** It is the recommended size. */
  recommended: boolean;
  probability: number;
}

/** `close`: the dialog closed; size = the size chosen or recommended last, or null. */
export interface SizeAdvisorCloseDetail {
  size: string | null;
  /** "button" (✕), "dismiss" (Escape / backdrop), "api" (element.close()). */
  reason: "button" | "dismiss" | "api";
}

/** `error`: something the shopper sees as a message. */
export interface SizeAdvisorErrorDetail {
  /**
   * ChartLoad (the chart URL failed), SizeChart (the chart is invalid), Engine (the advisor's own
   * files failed), InvalidInput (an answer is not a number or out of range; `field` names the
   * input), Body (the 3D view failed), or a BodyfitError code from the engine.
   */
  code: "ChartLoad" | "Engine" | "InvalidInput" | "Body" | BodyfitErrorCode;
  message: string;
  /** The attribute ("chart") or input name ("h-cm", "w-lb", "answer", …), or null. */
  field: string | null;
}

export interface SizeAdvisorEventMap {
  ready: CustomEvent<SizeAdvisorReadyDetail>;
  recommend: CustomEvent<SizeAdvisorRecommendDetail>;
  select: CustomEvent<SizeAdvisorSizeDetail>;
  "add-to-cart": CustomEvent<SizeAdvisorSizeDetail>;
  close: CustomEvent<SizeAdvisorCloseDetail>;
  error: CustomEvent<SizeAdvisorErrorDetail>;
}

/**
 * The element. Attributes (all live): chart (URL of a bodyfit-sizechart/1 file), in-stock (size
 * labels, space or comma separated), sex (female | male, for unisex charts), units (metric | us |
 * uk), locale (BCP 47; en and de catalogues), fit (tight | regular | loose), model-base (folder
 * URL of the <sex>.bfmodel files "See my body" loads; default "models/").
 */
export declare class SizeAdvisorElement extends HTMLElement {
  static readonly observedAttributes: string[];
  /** Opens the dialog, loading the advisor first if needed. */
  open(): Promise<void>;
  close(): void;
  /** Deletes every measurement held, in memory and remembered on this device. */
  forget(): void;
  addEventListener<K extends keyof SizeAdvisorEventMap>(
    type: K,
    listener: (this: SizeAdvisorElement, ev: SizeAdvisorEventMap[K]) => unknown,
    options?: boolean | AddEventListenerOptions,
  ): void;
  addEventListener(
    type: string,
    listener: EventListenerOrEventListenerObject,
    options?: boolean | AddEventListenerOptions,
  ): void;
}

declare global {
  interface HTMLElementTagNameMap {
    "bodyfit-size-advisor": SizeAdvisorElement;
  }
}
