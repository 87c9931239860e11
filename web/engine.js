// The estimator off the main thread: one bodyfit worker (the package's createBodyfitWorker), the
// female and male models loaded in it on demand, and the bookkeeping the page needs on top of the
// package's "latest wins": a sequence number so a stale answer is never shown after a newer one,
// and round-trip times per stage as the page sees them.
import { createBodyfitWorker, SupersededError } from "bodyfit";
import modelFiles from "virtual:bodyfit-models";

// Shipped beside index.html by vite.config.js, named by their content hash; relative, so any
// sub-path works.
export function modelUrl(sex) {
  return new URL(modelFiles[sex], document.baseURI);
}

export class Engine {
  constructor() {
    this.worker = null;
    this.models = new Map(); // sex → Promise<WorkerModel>
    this.firstModels = new Map(); // sex → Promise<WorkerModel>: its preview, or the whole if first
    this.onProgress = null; // (sex, {loaded, total, preview}) as the model file arrives
    this.sequence = 0;
    this.pending = 0;
    this.onRestart = null;
  }

  /**
   * Starts the worker (memoised while it succeeds; Retry calls it again after a failure). The
   * worker downloads and loads `preloadSex`'s model beside its own wasm, without this thread.
   */
  start(preloadSex) {
    const preload = preloadSex ? [modelUrl(preloadSex)] : [];
    this.started ??= createBodyfitWorker({ preload }).then(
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
      let first;
      const firstModel = new Promise((resolve, reject) => (first = { resolve, reject }));
      const onProgress = (progress) => {
        if (progress.preview) first.resolve(progress.preview);
        this.onProgress?.(sex, progress);
      };
      const loading = this.start(sex).then((worker) =>
        worker.loadModel(modelUrl(sex), { onProgress }),
      );
      loading.then(first.resolve, first.reject);
      loading.catch(() => {
        this.models.delete(sex);
        this.firstModels.delete(sex);
      });
      firstModel.catch(() => {});
      this.models.set(sex, loading);
      this.firstModels.set(sex, firstModel);
    }
    return this.models.get(sex);
  }

  /**
   * The first usable model of a sex: the preview of its leading components, which arrives before
   * the whole file (the page shows a linear body from it), or the whole model if that is first.
   */
  firstModel(sex) {
    this.model(sex);
    return this.firstModels.get(sex);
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
    this.firstModels.clear();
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
