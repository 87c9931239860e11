// The size recommendation's friendly layer (index.d.ts: Sizing, SizeChart): a sizing model loaded
// from a `bodyfit-sizing/1` file or taken from a loaded mesh model, charts parsed against it, and
// recommendations as the plain object of the core's one JSON shape (recommendationToJson, what
// `bodyfit size` prints). Argument shapes fail in args.js as TypeError before anything reaches
// wasm; data errors come back from the core as BodyfitError (ModelFormat for a bad sizing file,
// SizeChart for a bad chart, InvalidArgument / MeasurementOutOfRange for bad measurements).
import {
  deepFreeze,
  checkMeasurements,
  checkRecommendOptions,
  chartText,
  describe,
  isJsonSource,
  isJsonText,
  jsonText,
  readSource,
} from "./args.js";
import { BodyfitError, unwrap } from "./errors.js";

// Frees the wasm side of a sizing model or chart that was garbage-collected without dispose().
const unreleased =
  typeof FinalizationRegistry === "function"
    ? new FinalizationRegistry((handle) => handle.delete())
    : null;

// chart → its live _SizeChart handle (null once disposed): Sizing.recommend reads it here.
const chartHandles = new WeakMap();

/** A handle's `info`, or its delete() and the error: a handle never leaks half-built. */
function adopt(handle, build) {
  try {
    return build();
  } catch (e) {
    handle.delete();
    throw e;
  }
}

export class SizeChart {
  #handle;

  constructor(handle, infoText) {
    this.#handle = handle;
    /** The chart as the engine read it (sizeChartToJson: mm, defaults filled in). */
    this.info = deepFreeze(JSON.parse(infoText));
    chartHandles.set(this, handle);
    unreleased?.register(this, handle, this);
  }

  get disposed() {
    return this.#handle === null;
  }

  dispose() {
    if (this.#handle === null) return;
    unreleased?.unregister(this);
    this.#handle.delete();
    this.#handle = null;
    chartHandles.set(this, null);
  }
}

export class Sizing {
  #handle;

  constructor(handle) {
    this.#handle = handle;
    const info = handle._info();
    this.sex = info.sex;
    this.measurements = Object.freeze(info.measurements.map((m) => Object.freeze(m)));
    this.measurementNames = Object.freeze(info.measurements.map((m) => m.name));
    this.provenance = deepFreeze(JSON.parse(info.provenance));
    unreleased?.register(this, handle, this);
  }

  get disposed() {
    return this.#handle === null;
  }

  #live() {
    if (this.#handle === null)
      throw new BodyfitError("InvalidArgument", "this sizing model has been disposed");
    return this.#handle;
  }

  /** The `bodyfit-sizing/1` text of this model (what loadSizing reads back to an equal one). */
  toJson() {
    return this.#live()._toJson();
  }

  parseChart(chart) {
    const text = chartText(chart);
    const raw = unwrap(this.#live()._parseChart(text));
    return adopt(raw.chart, () => new SizeChart(raw.chart, raw.info));
  }

  recommend(chart, measurements, options) {
    if (!(chart instanceof SizeChart))
      throw new TypeError("chart must be a SizeChart (from sizing.parseChart)");
    const { names, values } = checkMeasurements(measurements);
    const { fit, inStock, entrySd, askNext } = checkRecommendOptions(options);
    const handle = this.#live();
    const chartHandle = chartHandles.get(chart);
    if (!chartHandle) throw new BodyfitError("InvalidArgument", "this chart has been disposed");
    const raw = unwrap(
      handle._recommend(chartHandle, names, values, fit, inStock, entrySd, askNext),
    );
    return JSON.parse(raw.json);
  }

  dispose() {
    if (this.#handle === null) return;
    unreleased?.unregister(this);
    this.#handle.delete();
    this.#handle = null;
  }
}

/** Bodyfit.loadSizingJson: a sizing model from its text, bytes or parsed object. */
export function loadSizingJson(raw, source) {
  const { sizing } = unwrap(raw._loadSizingJson(jsonText(source, "sizing")));
  return adopt(sizing, () => new Sizing(sizing));
}

/** Bodyfit.loadSizing: JSON text / bytes / object as loadSizingJson, else a URL or path. */
export async function loadSizing(raw, source) {
  if (source instanceof URL || (typeof source === "string" && !isJsonText(source)))
    return loadSizingJson(raw, await readSource(source, "sizing"));
  if (typeof source !== "string" && !isJsonSource(source))
    throw new TypeError(
      `sizing must be a URL, a path, JSON text, its bytes or a plain object, got ${describe(source)}`,
    );
  return loadSizingJson(raw, source);
}

/** Model.sizing: the sizing model of a loaded mesh model (its handle, null once disposed). */
export function sizingOfModel(modelHandle) {
  if (modelHandle === null)
    throw new BodyfitError("InvalidArgument", "this model has been disposed");
  const { sizing } = unwrap(modelHandle._sizing());
  return adopt(sizing, () => new Sizing(sizing));
}
