// Page entry: loads the bodyfit wasm module and the default body asset, shows the body.
// State is mirrored on <body data-state="loading|ready|error"> and on window.__bodyfit (a test hook).
import { createBodyfit, BodyfitError } from "bodyfit";
import bodyUrl from "./generated/default_body.bfm?url";
import { Viewer } from "./viewer.js";

// The UI maps error codes to text; it never parses messages (DESIGN.md, "Errors").
const kErrorText = {
  ModuleLoad: "The bodyfit WebAssembly module failed to load.",
  AssetFetch: "The default body could not be downloaded.",
  ModelFormat: "The default body file is damaged or is not a bodyfit model.",
  ModelVersion: "The default body file was made for a different version of bodyfit.",
  WebGL: "WebGL is not available in this browser, so the body cannot be drawn.",
};
const kDefaultErrorText = "Something went wrong while loading the body.";

class AppError extends Error {
  constructor(code, message, options) {
    super(message, options);
    this.name = "AppError";
    this.code = code;
  }
}

const ui = {
  viewport: document.getElementById("viewport"),
  status: document.getElementById("status-text"),
  error: document.getElementById("error"),
  errorMessage: document.getElementById("error-message"),
  errorDetail: document.getElementById("error-detail"),
  retry: document.getElementById("retry"),
};

const hook = {
  state: "loading",
  ready: null, // Promise<boolean>: true once the body is shown, false on error
  vertexCount: 0,
  triangleCount: 0,
  loadMs: null, // time createBodyfit() took, ms
  version: null,
  error: null, // { code, message }
};
window.__bodyfit = hook;

let viewer = null;
let modulePromise = null;

// Memoised while it succeeds; a failed load is forgotten so that Retry loads again.
function loadModule() {
  if (modulePromise === null) {
    const start = performance.now();
    modulePromise = createBodyfit().then(
      (bodyfit) => ({ bodyfit, loadMs: performance.now() - start }),
      (err) => {
        modulePromise = null;
        throw err instanceof BodyfitError
          ? err
          : new AppError("ModuleLoad", String(err), { cause: err });
      },
    );
  }
  return modulePromise;
}

async function fetchAsset(url) {
  let response;
  try {
    response = await fetch(url);
  } catch (err) {
    throw new AppError("AssetFetch", `${url}: ${err.message}`, { cause: err });
  }
  if (!response.ok) throw new AppError("AssetFetch", `${url}: HTTP ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}

function createViewer() {
  try {
    return new Viewer(ui.viewport);
  } catch (err) {
    throw new AppError("WebGL", err.message, { cause: err });
  }
}

function setState(state) {
  hook.state = state;
  document.body.dataset.state = state;
  ui.error.hidden = state !== "error";
  ui.retry.disabled = state === "loading";
}

function showError(err) {
  const code = err?.code ?? "Unknown";
  const message = err?.message ?? String(err);
  console.error("bodyfit:", err);
  hook.error = { code, message };
  ui.errorMessage.textContent = kErrorText[code] ?? kDefaultErrorText;
  ui.errorDetail.textContent = `${code}: ${message}`;
  ui.status.textContent = "Failed to load";
  setState("error");
  ui.retry.focus();
}

async function load() {
  setState("loading");
  hook.error = null;
  ui.status.textContent = "Loading…";
  viewer ??= createViewer();
  const [{ bodyfit, loadMs }, bytes] = await Promise.all([loadModule(), fetchAsset(bodyUrl)]);
  const mesh = bodyfit.decodeMesh(bytes);
  viewer.setMesh(mesh.positions, mesh.indices);

  Object.assign(hook, {
    vertexCount: mesh.vertexCount,
    triangleCount: mesh.triangleCount,
    loadMs,
    version: bodyfit.version,
  });
  const count = (n) => n.toLocaleString("en-US");
  ui.status.textContent =
    `${count(mesh.vertexCount)} vertices · ${count(mesh.triangleCount)} triangles · ` +
    `wasm loaded in ${Math.round(loadMs)} ms · bodyfit ${bodyfit.version}`;
  setState("ready");
}

function start() {
  hook.ready = load().then(
    () => true,
    (err) => {
      showError(err);
      return false;
    },
  );
}

ui.retry.addEventListener("click", start);
start();
