// The main-thread client of bodyfit/worker (index.d.ts: createBodyfitWorker). Three rules:
//   1. Latest wins, per model: at most one estimate is in the worker at a time; an estimate not
//      sent yet is replaced by a newer one for the same model (the old promise rejects with
//      SupersededError). One already running completes, so results arrive in request order and
//      a UI being dragged still updates at the worker's pace.
//   2. A crashed module (the worker reports a WebAssembly.RuntimeError, throws an uncaught error
//      or exits) is replaced: the requests it held reject with WorkerCrashedError, a new worker
//      starts, every live model is loaded again from the bytes kept here, and queued estimates go
//      on.
//   3. Argument shapes are checked here, before posting (TypeError as on the main thread).
// Sizing models and charts (size recommendation) follow the same rules: recommendations are
// latest wins per sizing model, in the same one-at-a-time queue as estimates, and a restart loads
// every live sizing model (from its bodyfit-sizing/1 text, kept here) and chart again.
import {
  deepFreeze,
  asBytes,
  chartText,
  checkMeasurements,
  checkOptions,
  checkRecommendOptions,
  describe,
  isJsonSource,
  isJsonText,
  isNode,
  jsonText,
  resolveLocation,
} from "./args.js";
import { BodyfitError, SupersededError, WorkerCrashedError, errorFromData } from "./errors.js";

/** A node:worker_threads Worker behind the DOM Worker interface the client uses. */
async function nodeWorker(url) {
  const threads = "node:worker_threads";
  const { Worker } = await import(/* @vite-ignore */ threads);
  const worker = new Worker(url instanceof URL ? url : new URL(url));
  const adapter = {
    onmessage: null,
    onerror: null,
    terminated: false,
    postMessage: (message, transfer) => worker.postMessage(message, transfer),
    terminate: () => {
      adapter.terminated = true;
      worker.terminate();
    },
  };
  worker.on("message", (data) => adapter.onmessage?.({ data }));
  worker.on("error", (error) => adapter.onerror?.({ message: error?.message, error }));
  worker.on("exit", (code) => {
    if (!adapter.terminated) adapter.onerror?.({ message: `worker exited with code ${code}` });
  });
  return adapter;
}

async function spawn(options) {
  if (options.createWorker) return options.createWorker();
  // A variable, not a literal: bundlers must not copy worker.js as a raw asset for this branch.
  const script = "./worker.js";
  if (isNode) return nodeWorker(options.workerUrl ?? new URL(script, import.meta.url));
  if (options.workerUrl) return new Worker(options.workerUrl, { type: "module" });
  // This literal form is what Vite (and webpack, Parcel) recognise and bundle.
  return new Worker(new URL("./worker.js", import.meta.url), { type: "module" });
}

class WorkerClient {
  #options;
  #worker = null;
  #nextId = 1;
  #nextModelId = 1;
  #requests = new Map(); // id -> {resolve, reject, onUpdate?}
  #models = new Map(); // modelId -> {bytes, model}
  #previews = new Set(); // modelIds whose preview (a prefix's model) is loaded, not yet the whole
  #nextSizingId = 1;
  #sizings = new Map(); // sizingId -> {json, sizing}
  #nextChartId = 1;
  #charts = new Map(); // chartId -> {text, sizingId, sizingJson}
  #chartIds = new WeakMap(); // a WorkerSizeChart -> its chartId
  // "model:<id>" / "sizing:<id>" -> the queued estimate / recommendation {message, resolve, reject}
  #pending = new Map();
  #inFlight = null; // the estimate request id in the worker
  #ready = null; // resolves when the worker is up with every live model loaded
  #state = "starting"; // starting | ready | restarting | broken | disposed
  version = "";
  restarts = 0;
  onrestart = null;

  constructor(options) {
    this.#options = options;
  }

  async start() {
    this.#ready = this.#boot([]);
    await this.#ready;
    return this;
  }

  async #boot(models) {
    const worker = await spawn(this.#options);
    this.#worker = worker;
    worker.onmessage = (event) => this.#onMessage(worker, event.data);
    worker.onerror = (event) => {
      event?.preventDefault?.();
      this.#crash(worker, event?.message ?? String(event?.error ?? "worker error"));
    };
    const wasmUrl = this.#options.wasmUrl ? String(this.#options.wasmUrl) : undefined;
    // A restart reloads the live models from their bytes instead.
    const preload = this.restarts === 0 ? this.#options.preload : undefined;
    const ready = await this.#send({ type: "init", wasmUrl, preload });
    this.version = ready.version;
    for (const [modelId, entry] of models) {
      await this.#sendModel(modelId, entry.bytes);
      // Disposed while the restart ran: free it in the new worker too.
      if (!this.#models.has(modelId)) await this.#send({ type: "disposeModel", modelId });
    }
    for (const [sizingId, entry] of [...this.#sizings]) {
      await this.#send({ type: "loadSizing", sizingId, text: entry.json });
      if (!this.#sizings.has(sizingId)) await this.#send({ type: "disposeSizing", sizingId });
    }
    for (const [chartId, { text, sizingId, sizingJson }] of [...this.#charts]) {
      await this.#send({ type: "parseChart", chartId, sizingId, text, sizingJson });
      if (!this.#charts.has(chartId)) await this.#send({ type: "disposeChart", chartId });
    }
    this.#state = "ready";
    this.#pump();
  }

  #send(message, transfer = [], onUpdate = undefined) {
    const id = this.#nextId++;
    return new Promise((resolve, reject) => {
      if (this.#worker === null) return reject(new WorkerCrashedError("the worker is not running"));
      this.#requests.set(id, { resolve, reject, onUpdate });
      this.#worker.postMessage({ ...message, id }, transfer);
    });
  }

  #sendModel(modelId, bytes) {
    const copy = bytes.slice();
    return this.#send({ type: "loadModel", modelId, bytes: copy.buffer }, [copy.buffer]);
  }

  #onMessage(worker, response) {
    if (worker !== this.#worker) return;
    if (response.type === "crashed") return this.#crash(worker, response.message);
    const request = this.#requests.get(response.id);
    if (!request) return;
    // A progressive load's "progress" and "preview" messages come before its one response.
    if (response.type === "progress" || response.type === "preview")
      return request.onUpdate?.(response);
    this.#requests.delete(response.id);
    if (response.type === "error") request.reject(errorFromData(response.error));
    else request.resolve(response);
  }

  #crash(worker, message) {
    if (worker !== this.#worker || this.#state === "disposed") return;
    worker.onmessage = worker.onerror = null;
    worker.terminate();
    this.#worker = null;
    const failed = [...this.#requests.values()];
    this.#requests.clear();
    this.#inFlight = null;
    for (const r of failed) r.reject(new WorkerCrashedError(message));
    if (this.#state !== "ready") {
      // It crashed while starting or restarting: give up rather than loop.
      this.#state = "broken";
      this.#rejectQueued(() => new WorkerCrashedError(message));
      return;
    }
    this.#state = "restarting";
    this.restarts++;
    this.#ready = this.#boot([...this.#models]).then(
      () => this.onrestart?.(this.restarts),
      (e) => {
        this.#state = "broken";
        this.#rejectQueued(() => new WorkerCrashedError(`restart failed: ${e.message}`));
      },
    );
  }

  #rejectQueued(makeError) {
    const queued = [...this.#pending.values()];
    this.#pending.clear();
    for (const q of queued) q.reject(makeError());
  }

  #pump() {
    if (this.#state !== "ready" || this.#inFlight !== null) return;
    const next = this.#pending.entries().next();
    if (next.done) return;
    const [slot, queued] = next.value;
    this.#pending.delete(slot);
    const id = this.#nextId;
    this.#inFlight = id;
    const settle = () => {
      if (this.#inFlight === id) this.#inFlight = null;
      this.#pump();
    };
    this.#send(queued.message).then(
      (response) => {
        queued.resolve(response.result);
        settle();
      },
      (error) => {
        queued.reject(error);
        settle();
      },
    );
  }

  #usable() {
    if (this.#state === "disposed") throw new BodyfitError("InvalidArgument", "worker disposed");
    if (this.#state === "broken")
      throw new WorkerCrashedError("the worker crashed and could not be restarted");
  }

  async loadModel(source, options = {}) {
    if (options === null || typeof options !== "object")
      throw new TypeError("loadModel(source, options): options must be an object");
    const { onProgress } = options;
    if (onProgress !== undefined && typeof onProgress !== "function")
      throw new TypeError("loadModel(source, options): onProgress must be a function");
    this.#usable();
    const isBytes = source instanceof Uint8Array || source instanceof ArrayBuffer;
    // Bytes are copied (the caller keeps its own); URLs are fetched in the worker.
    const bytes = isBytes ? asBytes(source, "model").slice() : null;
    const url = isBytes ? null : resolveLocation(source);
    do {
      await this.#ready; // again if a crash began a restart meanwhile
      this.#usable();
    } while (this.#state !== "ready");
    const modelId = this.#nextModelId++;
    // With onProgress a URL loads progressively: progress as it arrives and, for a packed file,
    // a preview model (its leading components) before the whole (index.d.ts: ModelProgress).
    let loaded = null; // a preview is reported with the bytes the last progress counted
    const onUpdate = (update) => {
      let preview;
      if (update.type === "preview") {
        this.#previews.add(modelId);
        preview = this.#makeModel(modelId, update.info);
      }
      loaded = update.loaded ?? loaded;
      const total = update.total ?? update.fileBytes ?? null;
      onProgress({ loaded, total, preview });
    };
    let response;
    try {
      response = bytes
        ? await this.#sendModel(modelId, bytes)
        : await this.#send(
            { type: "loadModel", modelId, url, progressive: Boolean(onProgress) },
            [],
            onProgress ? onUpdate : undefined,
          );
    } finally {
      this.#previews.delete(modelId);
    }
    const model = this.#makeModel(modelId, response.info);
    this.#models.set(modelId, { bytes: bytes ?? new Uint8Array(response.bytes), model });
    return model;
  }

  #estimate(modelId, measurements, options) {
    return new Promise((resolve, reject) => {
      checkMeasurements(measurements); // throws into the promise: TypeError before posting
      const checked = checkOptions(options);
      this.#usable();
      if (!this.#models.has(modelId) && !this.#previews.has(modelId))
        throw new BodyfitError("InvalidArgument", "this model has been disposed");
      const message = {
        type: "estimate",
        modelId,
        measurements: { ...measurements },
        options: {
          stages: checked.stages,
          explain: checked.explain,
          ...(checked.timeBudgetMs > 0 ? { timeBudgetMs: checked.timeBudgetMs } : {}),
        },
      };
      this.#queue(`model:${modelId}`, { message, resolve, reject });
    });
  }

  /** Latest wins: `queued` replaces the request waiting in its slot and goes to the back. */
  #queue(slot, queued) {
    this.#pending.get(slot)?.reject(new SupersededError());
    this.#pending.delete(slot);
    this.#pending.set(slot, queued);
    this.#pump();
  }

  #disposeModel(modelId) {
    if (!this.#models.delete(modelId)) return;
    this.#pending.get(`model:${modelId}`)?.reject(new SupersededError("the model was disposed"));
    this.#pending.delete(`model:${modelId}`);
    if (this.#state === "ready") this.#send({ type: "disposeModel", modelId }).catch(() => {}); // a dead worker frees it all
  }

  #makeModel(modelId, info) {
    const client = this;
    let disposed = false;
    return {
      ...info,
      measurementNames: Object.freeze(info.measurementNames),
      measurements: Object.freeze(info.measurements.map((m) => Object.freeze(m))),
      get disposed() {
        return disposed;
      },
      estimate(measurements, options) {
        return client.#estimate(modelId, measurements, options);
      },
      sizing() {
        return client.#modelSizing(modelId);
      },
      dispose() {
        disposed = true;
        client.#disposeModel(modelId);
      },
    };
  }

  async #whenReady() {
    do {
      await this.#ready; // again if a crash began a restart meanwhile
      this.#usable();
    } while (this.#state !== "ready");
  }

  async loadSizing(source) {
    this.#usable();
    // JSON text, bytes or an object are sent as text; a URL or path is read in the worker.
    const isLocation = source instanceof URL || (typeof source === "string" && !isJsonText(source));
    if (!isLocation && typeof source !== "string" && !isJsonSource(source))
      throw new TypeError(
        `sizing must be a URL, a path, JSON text, its bytes or a plain object, got ${describe(source)}`,
      );
    const message = isLocation
      ? { type: "loadSizing", url: resolveLocation(source, "sizing") }
      : { type: "loadSizing", text: jsonText(source, "sizing") };
    await this.#whenReady();
    const sizingId = this.#nextSizingId++;
    return this.#addSizing(sizingId, await this.#send({ ...message, sizingId }));
  }

  async #modelSizing(modelId) {
    this.#usable();
    if (!this.#models.has(modelId))
      throw new BodyfitError("InvalidArgument", "this model has been disposed");
    await this.#whenReady();
    const sizingId = this.#nextSizingId++;
    return this.#addSizing(sizingId, await this.#send({ type: "modelSizing", modelId, sizingId }));
  }

  #addSizing(sizingId, response) {
    const sizing = this.#makeSizing(sizingId, response.info, response.json);
    this.#sizings.set(sizingId, { json: response.json, sizing });
    return sizing;
  }

  async #parseChart(sizingId, chart) {
    const text = chartText(chart);
    this.#usable();
    if (!this.#sizings.has(sizingId))
      throw new BodyfitError("InvalidArgument", "this sizing model has been disposed");
    // Its sizing model's text, to parse it again after a crash even once that model is disposed.
    const sizingJson = this.#sizings.get(sizingId).json;
    await this.#whenReady();
    const chartId = this.#nextChartId++;
    const response = await this.#send({ type: "parseChart", sizingId, chartId, text });
    const api = this.#makeChart(chartId, response.info);
    this.#charts.set(chartId, { text, sizingId, sizingJson });
    this.#chartIds.set(api, chartId);
    return api;
  }

  #recommend(sizingId, chart, measurements, options) {
    return new Promise((resolve, reject) => {
      const chartId = this.#chartIds.get(chart);
      if (chartId === undefined)
        throw new TypeError("chart must be a chart of this worker (from sizing.parseChart)");
      checkMeasurements(measurements); // throws into the promise: TypeError before posting
      const checked = checkRecommendOptions(options);
      this.#usable();
      if (!this.#sizings.has(sizingId))
        throw new BodyfitError("InvalidArgument", "this sizing model has been disposed");
      if (!this.#charts.has(chartId))
        throw new BodyfitError("InvalidArgument", "this chart has been disposed");
      const { fit, inStock, entrySd, askNext } = checked;
      const message = {
        type: "recommend",
        sizingId,
        chartId,
        measurements: { ...measurements },
        options: { fit, askNext, ...(inStock.length ? { inStock } : {}) },
      };
      if (entrySd >= 0) message.options.entrySd = entrySd;
      this.#queue(`sizing:${sizingId}`, { message, resolve, reject, chartId });
    });
  }

  #disposeSizing(sizingId) {
    if (!this.#sizings.delete(sizingId)) return;
    const slot = `sizing:${sizingId}`;
    this.#pending.get(slot)?.reject(new SupersededError("the sizing model was disposed"));
    this.#pending.delete(slot);
    if (this.#state === "ready") this.#send({ type: "disposeSizing", sizingId }).catch(() => {});
  }

  #disposeChart(chartId) {
    if (!this.#charts.delete(chartId)) return;
    for (const [slot, queued] of [...this.#pending])
      if (queued.chartId === chartId) {
        queued.reject(new SupersededError("the chart was disposed"));
        this.#pending.delete(slot);
      }
    if (this.#state === "ready") this.#send({ type: "disposeChart", chartId }).catch(() => {});
  }

  #makeSizing(sizingId, info, json) {
    const client = this;
    let disposed = false;
    return {
      sex: info.sex,
      measurementNames: Object.freeze(info.measurementNames),
      measurements: Object.freeze(info.measurements.map((m) => Object.freeze(m))),
      provenance: deepFreeze(info.provenance),
      get disposed() {
        return disposed;
      },
      toJson() {
        if (disposed)
          throw new BodyfitError("InvalidArgument", "this sizing model has been disposed");
        return json;
      },
      parseChart(chart) {
        return client.#parseChart(sizingId, chart);
      },
      recommend(chart, measurements, options) {
        return client.#recommend(sizingId, chart, measurements, options);
      },
      dispose() {
        disposed = true;
        client.#disposeSizing(sizingId);
      },
    };
  }

  #makeChart(chartId, info) {
    const client = this;
    let disposed = false;
    return {
      info: deepFreeze(info),
      get disposed() {
        return disposed;
      },
      dispose() {
        disposed = true;
        client.#disposeChart(chartId);
      },
    };
  }

  /** Test hook: makes the module trap; resolves once the worker has been restarted. */
  async crashForTesting() {
    this.#usable();
    if (this.#state !== "ready") await this.#ready; // else post now, before later requests
    await this.#send({ type: "crashForTesting" }).catch((e) => {
      if (!(e instanceof WorkerCrashedError)) throw e;
    });
    await this.#ready;
  }

  dispose() {
    if (this.#state === "disposed") return;
    this.#state = "disposed";
    this.#worker?.terminate();
    this.#worker = null;
    const failed = [...this.#requests.values()];
    this.#requests.clear();
    for (const r of failed) r.reject(new SupersededError("the worker was disposed"));
    this.#rejectQueued(() => new SupersededError("the worker was disposed"));
    this.#models.clear();
    this.#sizings.clear();
    this.#charts.clear();
  }
}

/** Starts a worker and resolves once its wasm module is loaded (index.d.ts). */
export async function createBodyfitWorker(options = {}) {
  if (options === null || typeof options !== "object")
    throw new TypeError("createBodyfitWorker(options): options must be an object");
  for (const key of ["wasmUrl", "workerUrl"])
    if (options[key] !== undefined && typeof options[key] !== "string")
      if (!(options[key] instanceof URL))
        throw new TypeError(`createBodyfitWorker(options): ${key} must be a string or a URL`);
  if (options.createWorker !== undefined && typeof options.createWorker !== "function")
    throw new TypeError("createBodyfitWorker(options): createWorker must be a function");
  if (options.preload !== undefined && !Array.isArray(options.preload))
    throw new TypeError("createBodyfitWorker(options): preload must be an array of URLs");
  const preload = options.preload?.map((source, i) => {
    if (typeof source !== "string" && !(source instanceof URL))
      throw new TypeError(`createBodyfitWorker(options): preload[${i}] must be a string or a URL`);
    return resolveLocation(source);
  });
  const client = new WorkerClient({ ...options, preload });
  try {
    await client.start();
  } catch (e) {
    client.dispose();
    throw e;
  }
  return publicApi(client);
}

/** The BodyfitWorker object: the client's public surface only. */
function publicApi(client) {
  return {
    get version() {
      return client.version;
    },
    get restarts() {
      return client.restarts;
    },
    get onrestart() {
      return client.onrestart;
    },
    set onrestart(callback) {
      client.onrestart = callback;
    },
    loadModel: (source, options) => client.loadModel(source, options),
    loadSizing: (source) => client.loadSizing(source),
    dispose: () => client.dispose(),
    /** Not public (not in index.d.ts): the crash-restart tests' way to crash the module. */
    _crashForTesting: () => client.crashForTesting(),
  };
}
