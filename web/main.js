// Page entry: wires the viewer, the measurement editor and the estimator (a Web Worker) together.
// The page's state is page_state.js's; where it stands is mirrored on
// <body data-state="loading|ready|error"> and shown to tests by test_hook.js (window.__bodyfit).
// While a slider moves, a linear estimate runs once per frame; on release, the full one.
import { WorkerCrashedError } from "bodyfit";
import { kErrorText, errorCode } from "./error_text.js";
import { renderFitSummary } from "./fit_summary.js";
import { statusText } from "./status_line.js";
import { wireDropTarget } from "./drop_target.js";
import { MeasurementEditor } from "./editor.js";
import { Engine } from "./engine.js";
import { kPresets, kDefaultPreset, presetValues } from "./presets.js";
import { encodeState, decodeState } from "./url_state.js";
import { labelOf, rangeOf, quantise, quantiseWithin, acceptMeasurements } from "./measurements.js";
import { NoticePanel } from "./notice_panel.js";
import { copyText } from "./clipboard.js";
import { measurementsJson, parseMeasurementsJson, download } from "./measurements_file.js";
import { createUserState, createPageStatus, recordTiming, mark } from "./page_state.js";
import { installTestHook } from "./test_hook.js";
import { registerOffline } from "./offline.js";
import { progressText } from "./load_progress.js";
import { turnView, zoomView } from "./view_steps.js";

const $ = (id) => document.getElementById(id);
const ui = {
  viewport: $("viewport"),
  status: $("status-text"),
  error: $("error"),
  errorMessage: $("error-message"),
  errorDetail: $("error-detail"),
  retry: $("retry"),
  editor: $("editor"),
  presets: $("preset-buttons"),
  reset: $("reset"),
  fitSummary: $("fit-summary"),
  warnings: $("warnings"),
  tapes: $("show-tapes"),
  copyLink: $("copy-link"),
  copyFeedback: $("copy-feedback"),
  importFile: $("import-file"),
  dropOverlay: $("drop-overlay"),
  focusCaption: $("focus-caption"),
  focusTitle: $("focus-title"),
  focusDescription: $("focus-description"),
  pose: $("pose"),
  vrmDialog: $("vrm-dialog"),
  vrmForm: $("vrm-form"),
};

const state = createUserState();
const page = createPageStatus();

const engine = new Engine();
engine.onProgress = (sex, progress) => {
  if (sex === state.sex) $("load-progress").textContent = progressText(progress);
};
let viewer = null;
let model = null; // the WorkerModel of state.sex
let lastResult = null;
let lastShownSequence = 0;
let dragFrame = 0;
let crashesInARow = 0;

installTestHook(page, {
  engine,
  state,
  viewer: () => viewer,
  model: () => model,
  runFull: () => run("full"),
});

const notices = new NoticePanel(
  {
    panel: $("notice"),
    text: $("notice-text"),
    retry: $("notice-retry"),
    close: $("notice-close"),
  },
  (error) => (page.error = error),
);

const editor = new MeasurementEditor(ui.editor, {
  onValue(name, value, phase) {
    state.values[name] = quantiseWithin(value, name, rangeOf(measurementOf(name)));
    state.included.add(name);
    if (phase === "drag") scheduleLinear();
    else commit();
  },
  onInclude(name, included) {
    if (included) {
      // It starts where the model predicted it, so including it does not move the body.
      let value = lastResult?.predicted?.[name]?.mean ?? state.values[name];
      if (!Number.isFinite(value)) value = measurementOf(name).populationMean;
      state.values[name] = quantiseWithin(value, name, rangeOf(measurementOf(name)));
      state.included.add(name);
    } else {
      state.included.delete(name);
    }
    commit();
  },
  onFocus(name) {
    state.focused = name;
    showTapes();
    const m = name && measurementOf(name);
    ui.focusCaption.hidden = !m;
    if (m) {
      ui.focusTitle.textContent = labelOf(name);
      ui.focusDescription.textContent = m.description;
    }
  },
});

function measurementOf(name) {
  return model.measurements.find((m) => m.name === name);
}

// ---- estimates -----------------------------------------------------------------------------

function requestedMeasurements() {
  const out = {};
  for (const name of model.measurementNames) {
    if (state.included.has(name) && Number.isFinite(state.values[name]))
      out[name] = state.values[name];
  }
  return out;
}

/** A linear estimate at the next frame; several slider events within a frame make one request. */
function scheduleLinear() {
  if (dragFrame) return;
  dragFrame = requestAnimationFrame(() => {
    dragFrame = 0;
    run("linear");
  });
}

/** A committed edit: the full estimate, the editor redrawn, the URL updated. */
function commit() {
  if (dragFrame) cancelAnimationFrame(dragFrame);
  dragFrame = 0;
  renderEditor();
  updateUrl();
  return run("full");
}

async function run(stages) {
  const current = model;
  const measurements = requestedMeasurements();
  if (Object.keys(measurements).length === 0) {
    showResult(meanBodyResult(current));
    return;
  }
  updateStatus(stages);
  // The first body's estimate shares the worker with the model load: it is counted in the
  // first-body time, not in the per-update medians.
  const firstLoad = page.state !== "ready";
  let answer;
  try {
    answer = await engine.estimate(current, measurements, stages);
  } catch (err) {
    if (err instanceof WorkerCrashedError) crashesInARow++;
    if (current === model) notices.show(err, () => retryAfter(err));
    updateStatus();
    return;
  }
  crashesInARow = 0;
  // Superseded, or a newer body (or another model) is already on screen.
  if (answer === null || current !== model || answer.sequence < lastShownSequence) {
    updateStatus();
    return;
  }
  lastShownSequence = answer.sequence;
  if (!firstLoad) {
    recordTiming(page.timings, stages, answer.roundTripMs);
    recordTiming(page.wasmTimings, stages, answer.result.timings?.total);
  }
  if (page.error?.code === "WorkerCrashed" && stages === "full") notices.hide();
  mark(page, "result");
  showResult(answer.result);
  updateStatus();
}

/**
 * Retry after a failed estimate. The package restarts a crashed worker by itself; after two
 * crashes in a row a fresh worker (and model) is started here, in case its restart failed.
 */
async function retryAfter(err) {
  if (err instanceof WorkerCrashedError && crashesInARow >= 2) {
    crashesInARow = 0;
    engine.reset();
    try {
      useModel(await engine.model(state.sex));
      renderEditor();
    } catch (loadErr) {
      notices.show(loadErr, () => retryAfter(loadErr));
      return;
    }
  }
  await run("full");
}

/** With nothing included the model's mean body stands in, every measurement predicted. */
function meanBodyResult(current) {
  const predicted = {};
  for (const m of current.measurements) {
    predicted[m.name] = { mean: m.populationMean, sd: m.populationSd };
  }
  return {
    ...current.meanBody,
    stages: "mean",
    requested: {},
    achieved: {},
    predicted,
    explain: {},
    warnings: [],
  };
}

function showResult(result) {
  lastResult = result;
  viewer.setBody(result);
  showTapes();
  editor.setResult(result);
  renderFitSummary(ui.fitSummary, ui.warnings, result, measurementOf);
  page.estimates++;
  page.vertexCount = result.positions.length / 3;
  page.triangleCount = result.indices.length / 3;
  page.result = {
    stages: result.stages,
    requested: result.requested,
    achieved: result.achieved,
    predicted: result.predicted,
    warnings: result.warnings,
  };
}

function showTapes() {
  if (!lastResult || !viewer) return;
  viewer.tapes.visible = state.tapes;
  viewer.setTapes(lastResult.explain, state.included, state.focused);
}

// ---- status and errors ----------------------------------------------------------------------

function updateStatus(running) {
  if (page.state === "error") return;
  ui.status.textContent = statusText({
    running,
    pending: engine.pending,
    sex: model ? state.sex : null,
    timings: page.timings,
    firstBodyMs: page.firstBodyMs,
    vertices: lastResult ? lastResult.positions.length / 3 : null,
  });
  document.body.dataset.busy = String(engine.pending > 0);
}

function setState(value) {
  page.state = value;
  document.body.dataset.state = value;
  ui.error.hidden = value !== "error";
  ui.retry.disabled = value === "loading";
}

function showError(err) {
  const code = errorCode(err);
  const message = err?.message ?? String(err);
  console.error("bodyfit:", err);
  page.error = { code, message };
  ui.errorMessage.textContent =
    code === "WorkerCrashed" || !kErrorText[code]
      ? "The body engine failed to start."
      : kErrorText[code];
  ui.errorDetail.textContent = `${code}: ${message}`;
  ui.status.textContent = "Failed to load";
  setState("error");
  ui.retry.focus();
}

// ---- state changes -----------------------------------------------------------------------------

function renderEditor() {
  editor.render({ values: state.values, included: state.included, units: state.units });
  for (const input of document.querySelectorAll('input[name="sex"]')) {
    input.checked = input.value === state.sex;
  }
  for (const input of document.querySelectorAll('input[name="units"]')) {
    input.checked = input.value === state.units;
  }
  ui.tapes.checked = state.tapes;
  ui.pose.value = state.pose;
}

function updateUrl() {
  if (!model) return;
  history.replaceState(null, "", encodeState(state, model.measurementNames));
}

function applyPreset(id) {
  state.values = {};
  for (const [name, value] of Object.entries(presetValues(id, model.measurements))) {
    state.values[name] = quantise(value, name);
  }
  state.included = new Set(Object.keys(state.values));
  editor.clearErrors();
}

/**
 * Takes measurements from a link or a file: known names within their range replace the current
 * set; the rest is reported, never sent. Returns false when nothing was usable.
 */
function applyMeasurements(values, source) {
  const { accepted, problems } = acceptMeasurements(values, model.measurements, state.units);
  if (Object.keys(accepted).length === 0) {
    notices.show(
      `Nothing usable in the ${source}${problems.length ? `: ${problems.join("; ")}` : ""}.`,
    );
    return false;
  }
  state.values = { ...state.values, ...accepted };
  state.included = new Set(Object.keys(accepted));
  editor.clearErrors();
  if (problems.length) notices.show(`Ignored from the ${source}: ${problems.join("; ")}.`);
  return true;
}

/** Switches the body model; kept values outside the new model's range are clamped into it. */
async function switchSex(sex) {
  if (sex === page.sex && model) return;
  state.sex = sex;
  ui.status.textContent = `Loading the ${sex} model…`;
  let next;
  try {
    next = await engine.model(sex);
  } catch (err) {
    if (state.sex !== sex) return;
    state.sex = page.sex; // the body on screen is still the other model's
    renderEditor();
    updateStatus();
    notices.show(err, () => switchSex(sex));
    return;
  }
  if (state.sex !== sex) return; // switched again meanwhile
  useModel(next);
  const clamped = [];
  for (const name of state.included) {
    const { min, max } = rangeOf(measurementOf(name));
    const v = state.values[name];
    if (v < min || v > max) {
      state.values[name] = quantiseWithin(v, name, { min, max });
      clamped.push(labelOf(name));
    }
  }
  if (clamped.length) notices.show(`Adjusted to the ${sex} model's range: ${clamped.join(", ")}.`);
  await commit();
}

function useModel(next) {
  model = next;
  page.sex = state.sex;
  page.modelVertexCount = model.vertexCount;
  page.measurementNames = [...model.measurementNames];
  lastShownSequence = engine.sequence; // answers for the previous model are stale
  editor.setModel(model.measurements);
  viewer?.setRig(model.rig ?? null);
  ui.pose.disabled = !model.rig;
}

// ---- start -----------------------------------------------------------------------------------

// three.js is most of the page's JavaScript: it loads as its own chunk while the worker compiles
// the wasm and the model downloads, instead of before them.
async function createViewer() {
  const { Viewer } = await import("./viewer.js");
  try {
    return new Viewer(ui.viewport);
  } catch (err) {
    throw Object.assign(new Error(err.message, { cause: err }), { code: "WebGL" });
  }
}

async function load() {
  mark(page, "script");
  setState("loading");
  page.error = null;
  ui.status.textContent = "Loading…";
  const link = decodeState(location.hash);
  if (link?.sex) state.sex = link.sex;
  if (link?.units) state.units = link.units;
  if (link?.tapes !== undefined) state.tapes = link.tapes;
  if (link?.pose) state.pose = link.pose;
  const loadingModel = engine.model(state.sex); // the worker downloads it beside its wasm
  engine.start().then(
    () => mark(page, "worker"),
    () => {},
  );
  loadingModel.then(
    () => mark(page, "modelArrived"), // in the page; "model" below also waits for the viewer
    () => {},
  );
  viewer ??= await createViewer();
  mark(page, "viewer");
  viewer.warmUp(); // the worker loads the model meanwhile, without this thread
  viewer.setPose(state.pose);
  // The file's leading components arrive first: their linear body goes on screen while the rest
  // of the file downloads, and the whole model refines it in place.
  useModel(await engine.firstModel(state.sex));
  mark(page, "model");
  if (!(link?.measurements && applyMeasurements(link.measurements, "link"))) {
    applyPreset(kDefaultPreset);
  }
  if (link?.problems?.length) notices.show(`Ignored from the link: ${link.problems.join(", ")}.`);
  renderEditor();
  updateUrl();
  // The linear estimate is on screen within milliseconds; the full one settles it right after.
  await run("linear");
  if (!lastResult) throw new Error("the first estimate failed");
  mark(page, "shown");
  // On screen: the frame that draws it has been composited once the frame after it starts (the
  // GPU work of a render() call runs after it returns; SwiftShader takes long for a first frame).
  await nextFrame();
  await nextFrame();
  mark(page, "painted");
  page.firstBodyMs ??= performance.now();
  const whole = await loadingModel;
  if (whole !== model) {
    useModel(whole);
    mark(page, "wholeModel");
    await run("linear");
  }
  setState("ready");
  await run("full");
  registerOffline();
}

function nextFrame() {
  return new Promise((resolve) => requestAnimationFrame(() => resolve()));
}

function start() {
  page.ready = load().then(
    () => true,
    (err) => {
      showError(err);
      return false;
    },
  );
}

// ---- controls --------------------------------------------------------------------------------

function createPresetButtons() {
  for (const preset of kPresets) {
    const button = document.createElement("button");
    button.type = "button";
    button.textContent = preset.title;
    button.title = preset.description;
    button.dataset.preset = preset.id;
    button.addEventListener("click", () => {
      applyPreset(preset.id);
      commit();
    });
    ui.presets.append(button);
  }
}

async function exportAs(kind) {
  if (!lastResult || !viewer?.hasBody) return;
  const base = `bodyfit-${state.sex}`;
  try {
    const { exportGlb, exportObj, exportStl } = await import("./exports.js");
    if (kind === "glb") download(await exportGlb(viewer.mesh), `${base}.glb`);
    if (kind === "obj") download(exportObj(viewer.mesh), `${base}.obj`);
    if (kind === "stl") download(exportStl(viewer.mesh), `${base}.stl`);
    if (kind === "rigged-glb" && rigged()) {
      const { exportRiggedGlb } = await import("./rig_export.js");
      const glb = await exportRiggedGlb(lastResult, model.rig, lastResult.joints);
      download(new Blob([glb], { type: "model/gltf-binary" }), `${base}-rigged.glb`);
    }
    if (kind === "vrm" && rigged()) ui.vrmDialog.showModal();
    if (kind === "json") {
      const { requested, achieved, predicted } = lastResult;
      download(
        measurementsJson({ sex: state.sex, requested, achieved, predicted }),
        `${base}.json`,
      );
    }
  } catch (err) {
    notices.show(`The ${kind.toUpperCase()} export failed: ${err.message}`);
  }
}

function rigged() {
  if (model?.rig && lastResult?.joints) return true;
  notices.show("This model has no skeleton: rigged exports need a model with a rig.");
  return false;
}

/** The export dialog's answers as VRM meta fields (rig_export.js vrmMeta checks them). */
function vrmMetaFromForm(form) {
  const data = new FormData(form);
  const meta = { name: data.get("name"), authors: [data.get("authors")] };
  for (const field of ["avatarPermission", "commercialUsage", "creditNotation", "modification"])
    meta[field] = data.get(field);
  for (const field of [
    "allowRedistribution",
    "allowExcessivelyViolentUsage",
    "allowExcessivelySexualUsage",
    "allowPoliticalOrReligiousUsage",
    "allowAntisocialOrHateUsage",
  ])
    meta[field] = data.get(field) === "on";
  return meta;
}

async function exportVrmFile(meta) {
  try {
    const { exportVrm } = await import("./rig_export.js");
    const vrm = await exportVrm(lastResult, model.rig, lastResult.joints, meta);
    download(new Blob([vrm], { type: "model/gltf-binary" }), `bodyfit-${state.sex}.vrm`);
  } catch (err) {
    notices.show(`The VRM export failed: ${err.message}`);
  }
}

async function importFile(file) {
  let parsed;
  try {
    parsed = parseMeasurementsJson(await file.text());
  } catch (err) {
    notices.show(`Could not import ${file.name}: ${err.message}.`);
    return;
  }
  if (parsed.sex && parsed.sex !== state.sex) await switchSex(parsed.sex);
  if (applyMeasurements(parsed.measurements, `file ${file.name}`)) await commit();
}

async function copyLink() {
  updateUrl();
  const copied = await copyText(location.href);
  ui.copyFeedback.textContent = copied ? "Link copied" : "Copy the address bar to share";
  setTimeout(() => (ui.copyFeedback.textContent = ""), 3000);
}

function wireControls() {
  createPresetButtons();
  ui.reset.addEventListener("click", () => {
    applyPreset(kDefaultPreset);
    notices.hide();
    commit();
  });
  for (const input of document.querySelectorAll('input[name="sex"]')) {
    input.addEventListener("change", () => input.checked && switchSex(input.value));
  }
  for (const input of document.querySelectorAll('input[name="units"]')) {
    input.addEventListener("change", () => {
      if (!input.checked) return;
      state.units = input.value;
      renderEditor();
      updateUrl();
    });
  }
  ui.tapes.addEventListener("change", () => {
    state.tapes = ui.tapes.checked;
    showTapes();
    updateUrl();
  });
  ui.pose.addEventListener("change", () => {
    state.pose = ui.pose.value;
    viewer?.setPose(state.pose);
    updateUrl();
  });
  ui.vrmForm.addEventListener("submit", (event) => {
    if (event.submitter?.value !== "export") return;
    exportVrmFile(vrmMetaFromForm(ui.vrmForm));
  });
  for (const button of document.querySelectorAll("[data-view]")) {
    button.addEventListener("click", () => viewer?.setView(button.dataset.view));
  }
  for (const button of document.querySelectorAll("[data-turn]")) {
    button.addEventListener("click", () => viewer && turnView(viewer, Number(button.dataset.turn)));
  }
  for (const button of document.querySelectorAll("[data-zoom]")) {
    button.addEventListener("click", () => viewer && zoomView(viewer, Number(button.dataset.zoom)));
  }
  for (const button of document.querySelectorAll("[data-export]")) {
    button.addEventListener("click", () => exportAs(button.dataset.export));
  }
  ui.retry.addEventListener("click", start);
  ui.copyLink.addEventListener("click", copyLink);
  ui.importFile.addEventListener("change", () => {
    const [file] = ui.importFile.files;
    if (file) importFile(file);
    ui.importFile.value = "";
  });
  ui.editor.addEventListener("submit", (e) => e.preventDefault());
  wireDropTarget(ui.dropOverlay, importFile);
  // A link pasted into the address bar of an open page changes only the fragment.
  window.addEventListener("hashchange", async () => {
    const link = decodeState(location.hash);
    if (!link || !model) return;
    if (link.units) state.units = link.units;
    if (link.tapes !== undefined) state.tapes = link.tapes;
    if (link.pose) {
      state.pose = link.pose;
      viewer?.setPose(state.pose);
    }
    if (link.sex && link.sex !== state.sex) await switchSex(link.sex);
    if (link.measurements) applyMeasurements(link.measurements, "link");
    commit();
  });
  engine.onRestart = () => {
    page.restartsCompleted++;
    updateStatus();
  };
}

wireControls();
start();
