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
    view: () => viewOf(from.viewer()),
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

/**
 * The camera (position, orbit target, distance; mm) and the body's bounding box projected on the
 * page: {left, top, right, bottom} in CSS pixels, from the eight corners of its 3D box. Tests
 * compare it with the boxes of what is drawn over the canvas.
 */
function viewOf(viewer) {
  if (!viewer?.hasBody) return null;
  const { camera, controls, mesh } = viewer;
  camera.updateMatrixWorld();
  const box = mesh.geometry.boundingBox;
  const rect = viewer.renderer.domElement.getBoundingClientRect();
  const screen = { left: Infinity, top: Infinity, right: -Infinity, bottom: -Infinity };
  for (const x of [box.min.x, box.max.x])
    for (const y of [box.min.y, box.max.y])
      for (const z of [box.min.z, box.max.z]) {
        const p = box.min.clone().set(x, y, z).applyMatrix4(mesh.matrixWorld).project(camera);
        const sx = rect.left + ((p.x + 1) / 2) * rect.width;
        const sy = rect.top + ((1 - p.y) / 2) * rect.height;
        screen.left = Math.min(screen.left, sx);
        screen.right = Math.max(screen.right, sx);
        screen.top = Math.min(screen.top, sy);
        screen.bottom = Math.max(screen.bottom, sy);
      }
  const xyz = (v) => ({ x: v.x, y: v.y, z: v.z });
  return {
    position: xyz(camera.position),
    target: xyz(controls.target),
    distance: camera.position.distanceTo(controls.target),
    canvas: { left: rect.left, top: rect.top, right: rect.right, bottom: rect.bottom },
    bodyBox: screen,
  };
}
