// The estimator off the main thread: one bodyfit worker (the package's createBodyfitWorker), the
// female and male models loaded in it on demand, and the bookkeeping the page needs on top of the
// package's "latest wins": a sequence number so a stale answer is never shown after a newer one,
// and round-trip times per stage as the page sees them.
import { createBodyfitWorker, BodyfitError, SupersededError } from "bodyfit";

// Shipped beside index.html by vite.config.js; relative, so any sub-path works.
export function modelUrl(sex) {
  return new URL(`models/${sex}.bfmodel`, document.baseURI);
}

/** The model's bytes; failures are BodyfitError 'Io', as the package reports its own fetches. */
async function fetchModel(sex) {
  const url = modelUrl(sex);
  let response;
  try {
    response = await fetch(url);
  } catch (err) {
    throw new BodyfitError("Io", `cannot fetch model ${url.href}: ${err.message}`);
  }
  if (!response.ok) {
    throw new BodyfitError("Io", `cannot fetch model ${url.href}: HTTP ${response.status}`);
  }
  return new Uint8Array(await response.arrayBuffer());
}

export class Engine {
  constructor() {
    this.worker = null;
    this.models = new Map(); // sex → Promise<WorkerModel>
    this.handedOver = new Map(); // sex → Promise<void>, see modelHandedOver
    this.sequence = 0;
    this.pending = 0;
    this.onRestart = null;
  }

  /** Starts the worker (memoised while it succeeds; Retry calls it again after a failure). */
  start() {
    this.started ??= createBodyfitWorker().then(
      (worker) => {
        this.worker = worker;
        worker.onrestart = (restarts) => this.onRestart?.(restarts);
        return worker;
      },
      (err) => {
        this.started = null;
        throw err;
      },
    );
    return this.started;
  }

  /** The model of a sex, loaded once (a failed load is forgotten, so Retry loads again). */
  model(sex) {
    if (!this.models.has(sex)) {
      // The download runs while the worker compiles its wasm, not after: on a first load these
      // are the two long steps, and they are independent.
      const bytes = fetchModel(sex);
      bytes.catch(() => {}); // reported through `loading` below
      const loading = this.start().then(async (worker) => worker.loadModel(await bytes));
      loading.catch(() => this.models.delete(sex));
      this.models.set(sex, loading);
      // The worker has both (the client posts the bytes within microtasks of this).
      this.handedOver.set(
        sex,
        Promise.all([this.started, bytes]).then(
          () => {},
          () => {},
        ),
      );
    }
    return this.models.get(sex);
  }

  /**
   * Resolves once the worker is running and the model's bytes have been passed to it (or that
   * failed): from then on the worker loads the model without needing this thread.
   */
  modelHandedOver(sex) {
    return this.handedOver.get(sex) ?? Promise.resolve();
  }

  /**
   * Estimates a body. Resolves to {result, roundTripMs, sequence} or to null when a newer request
   * superseded this one before it ran; rejects as WorkerModel.estimate does.
   */
  async estimate(model, measurements, stages) {
    const sequence = ++this.sequence;
    const start = performance.now();
    this.pending++;
    try {
      const result = await model.estimate(measurements, { stages, explain: true });
      return { result, sequence, roundTripMs: performance.now() - start };
    } catch (err) {
      if (err instanceof SupersededError) return null;
      throw err;
    } finally {
      this.pending--;
    }
  }

  /** Drops the worker and every model; the next model() starts a new worker. */
  reset() {
    this.worker?.dispose();
    this.worker = null;
    this.started = null;
    this.models.clear();
    this.handedOver.clear();
  }

  /**
   * Test hook: makes the worker's wasm module trap, as a real WebAssembly.RuntimeError would; the
   * client then restarts the worker. The trap request is posted before this returns, so an
   * estimate requested right after meets the dying module. Returns false without a worker.
   * `_crashForTesting` is the package's own (undocumented) hook for its crash-restart tests.
   */
  crashForTesting() {
    if (!this.worker?._crashForTesting) return false;
    this.worker._crashForTesting().catch((err) => console.warn("bodyfit: crash hook", err));
    return true;
  }

  get restarts() {
    return this.worker?.restarts ?? 0;
  }
}
