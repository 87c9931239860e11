// The page's state, in two parts: what the user chose (mirrored in the URL fragment and the
// editor) and where the page stands (loading / ready / error, the body on screen, first-load
// milestones, round-trip times). main.js is the only writer; test_hook.js shows the second part to
// the browser tests, and the status line reads its timings.

// Round-trip times kept per stage for the medians in the status line and the test hook.
const kTimingWindow = 50;

export function createUserState() {
  return {
    sex: "female",
    units: "metric",
    tapes: true,
    pose: "rest", // rig.js kPoses; measurements are always taken on the rest pose
    values: {}, // model units (mm, kg), for every measurement the user has set
    included: new Set(), // the ones sent to the estimator
    focused: null,
  };
}

export function createPageStatus() {
  return {
    state: "loading", // also on <body data-state>
    ready: null, // Promise<boolean>: true once the first body is shown, false on error
    error: null, // { code, message } of the last failure shown
    sex: null, // of the model on screen
    modelVertexCount: 0, // what the loaded model reports
    measurementNames: [],
    vertexCount: 0, // of the body on screen
    triangleCount: 0,
    firstBodyMs: null, // from navigation start to the first body on screen
    marks: {}, // first-load milestones, ms from navigation start
    timings: { linear: [], pca: [], full: [] }, // round trips in the page, ms
    wasmTimings: { linear: [], pca: [], full: [] }, // the same in the worker (timings.total)
    estimates: 0, // bodies shown
    restartsCompleted: 0, // worker restarts that finished (the models loaded again)
    result: null, // the last body's { stages, requested, achieved, predicted, warnings }
  };
}

/** Keeps the last kTimingWindow times of one stage. */
export function recordTiming(timings, stages, ms) {
  timings[stages].push(ms);
  if (timings[stages].length > kTimingWindow) timings[stages].shift();
}

/** A first-load milestone, ms from navigation start; only its first time counts. */
export function mark(status, name) {
  status.marks[name] ??= Math.round(performance.now());
}
