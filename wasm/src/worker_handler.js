// The worker side of the message protocol (index.d.ts: WorkerRequest / WorkerResponse), apart
// from how messages arrive, so a DOM worker, a node:worker_threads worker and tests share it.
// Requests are handled one at a time in arrival order; each gets exactly one response.
import { createBodyfit } from "./index.js";
import { readSource } from "./args.js";
import { errorToData } from "./errors.js";

/** Typed arrays of an estimate result or model info, to transfer instead of copying. */
function transfers(value, out = []) {
  if (ArrayBuffer.isView(value)) out.push(value.buffer);
  else if (value && typeof value === "object")
    for (const v of Object.values(value)) transfers(v, out);
  return out;
}

function modelInfo(model) {
  const { sex, measurementNames, measurements, vertexCount, triangleCount, components } = model;
  return {
    sex,
    measurementNames: [...measurementNames],
    measurements: measurements.map((m) => ({ ...m })),
    vertexCount,
    triangleCount,
    faces: model.faces.slice(),
    components,
    rig: model.rig
      ? {
          ...model.rig,
          bones: [...model.rig.bones],
          parents: [...model.rig.parents],
          skinJoints: model.rig.skinJoints.slice(),
          skinWeights: model.rig.skinWeights.slice(),
        }
      : null,
    meanBody: {
      ...model.meanBody,
      joints: model.meanBody.joints ? model.meanBody.joints.slice() : null,
      positions: model.meanBody.positions.slice(),
      indices: model.meanBody.indices.slice(),
      normals: model.meanBody.normals.slice(),
    },
  };
}

/** What a sizing model is, as it crosses to the client (index.d.ts: SizingInfo). */
function sizingInfo(sizing) {
  const { sex, measurementNames, measurements, provenance } = sizing;
  return {
    sex,
    measurementNames: [...measurementNames],
    measurements: [...measurements],
    provenance,
  };
}

/**
 * Returns onMessage(request) for a worker whose responses go to post(response, transfer).
 * After a WebAssembly.RuntimeError the module is dead: that request and every later one is
 * answered with 'crashed', and the client replaces the worker.
 */
export function createWorkerHandler(post) {
  let bodyfit = null;
  let crashed = null;
  const models = new Map();
  const sizings = new Map(); // sizingId → Sizing
  const charts = new Map(); // chartId → SizeChart
  // init's preload URLs → Promise<{model, bytes}>: loaded as soon as the module is, then handed
  // to the first loadModel of that URL.
  const preloaded = new Map();
  let queue = Promise.resolve();

  /** Marks the module dead when `e` is a trap (WebAssembly.RuntimeError); true if it was. */
  function noteCrash(e) {
    if (!(e instanceof WebAssembly.RuntimeError)) return false;
    crashed = `the wasm module crashed: ${e.message}`;
    return true;
  }

  /** {model, bytes}: a model loaded from its file's bytes, which the client keeps for restarts. */
  function loadBytes(bytes) {
    return { model: bodyfit.loadModelBytes(bytes), bytes };
  }

  /** {model, bytes} of a URL: the preloaded one if there is one, else fetched now. */
  async function modelFromUrl(url) {
    const preload = preloaded.get(url);
    preloaded.delete(url);
    if (preload) return preload;
    return loadBytes(await readSource(url));
  }

  async function handle(request) {
    const { type, id } = request;
    if (crashed !== null) return post({ type: "crashed", id, message: crashed });
    try {
      if (type === "init") {
        bodyfit ??= await createBodyfit(request.wasmUrl ? { wasmUrl: request.wasmUrl } : {});
        return post({ type: "ready", id, version: bodyfit.version });
      }
      if (bodyfit === null) throw new Error(`'${type}' before 'init'`);
      switch (type) {
        case "loadModel": {
          models.get(request.modelId)?.dispose();
          models.delete(request.modelId);
          // A URL is fetched here (or was preloaded); its bytes go back, so the client can
          // reload the model after a crash.
          const fromUrl = request.url !== undefined;
          const { model, bytes } = fromUrl
            ? await modelFromUrl(request.url)
            : { model: bodyfit.loadModelBytes(request.bytes) };
          models.set(request.modelId, model);
          const info = modelInfo(model);
          const response = { type: "model", id, modelId: request.modelId, info };
          const transfer = transfers(info);
          if (fromUrl) {
            response.bytes =
              bytes.byteLength === bytes.buffer.byteLength ? bytes.buffer : bytes.slice().buffer;
            transfer.push(response.bytes);
          }
          return post(response, transfer);
        }
        case "estimate": {
          const model = models.get(request.modelId);
          if (!model) throw new Error(`no model ${request.modelId} in this worker`);
          const result = model.estimate(request.measurements, request.options);
          return post({ type: "result", id, result }, transfers(result));
        }
        case "loadSizing":
        case "modelSizing": {
          sizings.get(request.sizingId)?.dispose();
          sizings.delete(request.sizingId);
          let sizing;
          if (type === "modelSizing") {
            const model = models.get(request.modelId);
            if (!model) throw new Error(`no model ${request.modelId} in this worker`);
            sizing = model.sizing();
          } else {
            sizing = await bodyfit.loadSizing(request.url ?? request.text);
          }
          sizings.set(request.sizingId, sizing);
          // Its text goes back: the client reloads the sizing model from it after a crash.
          const info = sizingInfo(sizing);
          return post({
            type: "sizing",
            id,
            sizingId: request.sizingId,
            info,
            json: sizing.toJson(),
          });
        }
        case "parseChart": {
          charts.get(request.chartId)?.dispose();
          charts.delete(request.chartId);
          let sizing = sizings.get(request.sizingId);
          // A restart reparses a chart whose sizing model was disposed meanwhile from its text.
          const transient = !sizing && request.sizingJson !== undefined;
          if (transient) sizing = bodyfit.loadSizingJson(request.sizingJson);
          if (!sizing) throw new Error(`no sizing model ${request.sizingId} in this worker`);
          try {
            const chart = sizing.parseChart(request.text);
            charts.set(request.chartId, chart);
            return post({ type: "chart", id, chartId: request.chartId, info: chart.info });
          } finally {
            if (transient) sizing.dispose();
          }
        }
        case "recommend": {
          const sizing = sizings.get(request.sizingId);
          if (!sizing) throw new Error(`no sizing model ${request.sizingId} in this worker`);
          const chart = charts.get(request.chartId);
          if (!chart) throw new Error(`no chart ${request.chartId} in this worker`);
          const result = sizing.recommend(chart, request.measurements, request.options);
          return post({ type: "result", id, result });
        }
        case "disposeSizing":
          sizings.get(request.sizingId)?.dispose();
          sizings.delete(request.sizingId);
          return post({ type: "disposed", id });
        case "disposeChart":
          charts.get(request.chartId)?.dispose();
          charts.delete(request.chartId);
          return post({ type: "disposed", id });
        case "disposeModel":
          models.get(request.modelId)?.dispose();
          models.delete(request.modelId);
          return post({ type: "disposed", id });
        case "crashForTesting":
          bodyfit._trapForTesting();
          throw new Error("unreachable");
        default:
          throw new TypeError(`unknown request type '${type}'`);
      }
    } catch (e) {
      if (noteCrash(e)) return post({ type: "crashed", id, message: crashed });
      return post({ type: "error", id, error: errorToData(e) });
    }
  }

  /**
   * Starts init's preload downloads at once, beside the module's own, and queues their loading
   * right behind init: by the time the client asks for the model it is usually loaded.
   */
  function preload(urls) {
    for (const url of urls) {
      const bytes = readSource(url);
      bytes.catch(() => {}); // reported to the loadModel that claims it
      const loaded = queue.then(async () => {
        if (bodyfit === null || crashed !== null) throw new Error("the module did not start");
        const b = await bytes;
        try {
          return loadBytes(b);
        } catch (e) {
          noteCrash(e); // loading runs outside handle(): a trap must still end the module
          throw e;
        }
      });
      loaded.catch(() => {});
      preloaded.set(url, loaded);
      queue = loaded.then(
        () => {},
        () => {},
      );
    }
  }

  return (request) => {
    queue = queue.then(() => handle(request));
    if (request?.type === "init" && Array.isArray(request.preload)) preload(request.preload);
    return queue;
  };
}
