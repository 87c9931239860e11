// window.__bodyfit: a read-only view of the page for the browser tests and benchmarks
// (tests/web/, bench/first_body.mjs). The page never reads it; every field is live: `status` is
// page_state.js's page status, `from` gives the engine, the viewer, the model, the user's state and
// a full re-estimate.
export function installTestHook(status, from) {
  const hook = {
    get pending() {
      return from.engine.pending;
    },
    get restarts() {
      return from.engine.restarts; // crashes the current worker was restarted after
    },
    get rendering() {
      return from.viewer()?.rendering ?? null; // software or GPU, shadow kind, frames drawn
    },
    get pose() {
      return from.viewer()?.poseState ?? null; // name, skinned, left hand joint, tapes shown
    },
    measurementInfo: () => from.model()?.measurements.map((m) => ({ ...m })) ?? [],
    units: () => from.state.units,
    included: () => [...from.state.included],
    // Crashes the worker's module with the current body's estimate right behind it (same task,
    // so it reaches the dying module): the path a real trap during an estimate takes.
    crashWorkerForTesting: () => from.engine.crashForTesting() && (from.runFull(), true),
  };
  for (const key of Object.keys(status)) {
    Object.defineProperty(hook, key, { get: () => status[key], enumerable: true });
  }
  window.__bodyfit = hook;
  return hook;
}
