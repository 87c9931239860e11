// window.__bodyfit: a read-only view of the page for the browser tests and benchmarks
// (tests/web/, bench/first_body.mjs). The page never reads it; every field is live.
export function installTestHook(status, page) {
  const hook = {
    get pending() {
      return page.engine.pending;
    },
    get restarts() {
      return page.engine.restarts; // crashes the current worker was restarted after
    },
    get rendering() {
      return page.viewer()?.rendering ?? null; // software or GPU, shadow kind, frames drawn
    },
    measurementInfo: () => page.model()?.measurements.map((m) => ({ ...m })) ?? [],
    units: () => page.state.units,
    included: () => [...page.state.included],
    // Crashes the worker's module with the current body's estimate right behind it (same task,
    // so it reaches the dying module): the path a real trap during an estimate takes.
    crashWorkerForTesting: () => page.engine.crashForTesting() && (page.runFull(), true),
  };
  for (const key of Object.keys(status)) {
    Object.defineProperty(hook, key, { get: () => status[key], enumerable: true });
  }
  window.__bodyfit = hook;
  return hook;
}
