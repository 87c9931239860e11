// The worker side of the message protocol (index.d.ts: WorkerRequest / WorkerResponse), apart
// from how messages arrive, so a DOM worker, a node:worker_threads worker and tests share it.
// Requests are handled one at a time in arrival order; each gets exactly one response.
import { createBodyfit } from "./index.js";
import { errorToData } from "./errors.js";
import { previewPoint, startDownload } from "./download.js";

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
  // init's preload URLs → their downloads (download.js), started at once and handed to the first
  // loadModel of that URL.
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

  // A model's first full estimate builds stage 2's factored prior (~0.3 s in wasm). A page shows
  // the linear body first and asks for the full one next: so after a model's first linear
  // estimate the worker runs the full one at once, while the page draws the linear body, and
  // answers the page's request with it if the request is the same. Once per model.
  const ranAhead = new WeakSet();
  const fullAhead = new WeakMap(); // model → {key, result}
  const estimateKey = (request, stages) =>
    JSON.stringify([request.measurements, { ...request.options, stages }]);

  function runFullAhead(model, request) {
    ranAhead.add(model);
    const key = estimateKey(request, "full");
    const options = { ...request.options, stages: "full" };
    enqueue(() => {
      if (model.disposed) return;
      fullAhead.set(model, { key, result: model.estimate(request.measurements, options) });
    }).catch(() => {}); // the page's own request reports any error
  }

  /** The download of a URL: the preloaded one if there is one, else started now. */
  function downloadOf(url) {
    const download = preloaded.get(url) ?? startDownload(url);
    preloaded.delete(url);
    return download;
  }

  /** Runs `task` in the request queue (after what is queued), as handle() runs a request. */
  function enqueue(task) {
    const run = queue.then(async () => {
      if (crashed !== null) throw new Error(crashed);
      try {
        return await task();
      } catch (e) {
        noteCrash(e); // outside handle(): a trap must still end the module
        throw e;
      }
    });
    queue = run.then(
      () => {},
      () => {},
    );
    return run;
  }

  function replaceModel(modelId, model) {
    models.get(modelId)?.dispose();
    models.set(modelId, model);
  }

  function modelResponse(id, modelId, model, bytes) {
    const info = modelInfo(model);
    const response = { type: "model", id, modelId, info };
    const transfer = transfers(info);
    if (bytes) {
      response.bytes =
        bytes.byteLength === bytes.buffer.byteLength ? bytes.buffer : bytes.slice().buffer;
      transfer.push(response.bytes);
    }
    return post(response, transfer);
  }

  /**
   * A progressive load (request.progressive): the request queue goes on while the file arrives.
   * As bytes come in, "progress" messages {loaded, total}; once the leading components carrying
   * most of the variance are in, the model of that prefix under request.modelId and a "preview"
   * message with its info; at the end the whole model replaces it and the "model" response
   * answers the request (or an "error" one).
   */
  function loadProgressively(request) {
    const { id, modelId } = request;
    const download = downloadOf(request.url);
    let point = null;
    let previewed = false;
    let lastPosted = -Infinity;
    const stop = download.listen(() => {
      const bytes = download.bytes;
      point ??= previewPoint(bytes);
      const total = point?.fileBytes ?? null;
      if (bytes.length - lastPosted >= 32768 || download.complete) {
        lastPosted = bytes.length;
        post({ type: "progress", id, modelId, loaded: bytes.length, total });
      }
      if (previewed || download.complete || !point?.previewBytes) return;
      if (bytes.length < point.previewBytes) return;
      previewed = true;
      const prefix = bytes.slice(0, point.previewBytes);
      enqueue(() => {
        if (models.has(modelId)) return; // the whole model was quicker
        const loaded = bodyfit.loadModelPrefix(prefix);
        if (!loaded) return;
        replaceModel(modelId, loaded.model);
        const info = modelInfo(loaded.model);
        post({ type: "preview", id, modelId, info, fileBytes: loaded.fileBytes }, transfers(info));
      }).catch(() => {}); // the whole file reports what is wrong
    });
    download.done.then(
      (bytes) =>
        enqueue(() => {
          const model = bodyfit.loadModelBytes(bytes);
          replaceModel(modelId, model);
          return modelResponse(id, modelId, model, bytes);
        }).catch((e) => {
          if (crashed !== null) return post({ type: "crashed", id, message: crashed });
          return post({ type: "error", id, error: errorToData(e) });
        }),
      (e) => post({ type: "error", id, error: errorToData(e) }),
    );
    download.done.finally(stop).catch(() => {});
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
          if (request.url !== undefined && request.progressive) return loadProgressively(request);
          if (request.url !== undefined) {
            const { model, bytes } = loadBytes(await downloadOf(request.url).done);
            models.set(request.modelId, model);
            return modelResponse(id, request.modelId, model, bytes);
          }
          const model = bodyfit.loadModelBytes(request.bytes);
          models.set(request.modelId, model);
          return modelResponse(id, request.modelId, model, null);
        }
        case "estimate": {
          const model = models.get(request.modelId);
          if (!model) throw new Error(`no model ${request.modelId} in this worker`);
          const ahead = fullAhead.get(model);
          fullAhead.delete(model);
          if (
            ahead &&
            ahead.key === estimateKey(request, "full") &&
            request.options?.stages === "full"
          )
            return post({ type: "result", id, result: ahead.result }, transfers(ahead.result));
          const result = model.estimate(request.measurements, request.options);
          post({ type: "result", id, result }, transfers(result));
          if (request.options?.stages === "linear" && !ranAhead.has(model))
            runFullAhead(model, request);
          return;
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

  /** Starts init's preload downloads at once, beside the module's own. */
  function preload(urls) {
    for (const url of urls) if (!preloaded.has(url)) preloaded.set(url, startDownload(url));
  }

  return (request) => {
    queue = queue.then(() => handle(request));
    if (request?.type === "init" && Array.isArray(request.preload)) preload(request.preload);
    return queue;
  };
}
