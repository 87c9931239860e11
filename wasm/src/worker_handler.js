// The worker side of the message protocol (index.d.ts: WorkerRequest / WorkerResponse), apart
// from how messages arrive, so a DOM worker, a node:worker_threads worker and tests share it.
// Requests are handled one at a time in arrival order; each gets exactly one response.
import { createBodyfit } from "./index.js";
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
    meanBody: {
      ...model.meanBody,
      positions: model.meanBody.positions.slice(),
      indices: model.meanBody.indices.slice(),
      normals: model.meanBody.normals.slice(),
    },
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
  let queue = Promise.resolve();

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
          const model = bodyfit.loadModelBytes(request.bytes);
          models.set(request.modelId, model);
          const info = modelInfo(model);
          return post({ type: "model", id, modelId: request.modelId, info }, transfers(info));
        }
        case "estimate": {
          const model = models.get(request.modelId);
          if (!model) throw new Error(`no model ${request.modelId} in this worker`);
          const result = model.estimate(request.measurements, request.options);
          return post({ type: "result", id, result }, transfers(result));
        }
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
      if (e instanceof WebAssembly.RuntimeError) {
        crashed = `the wasm module crashed: ${e.message}`;
        return post({ type: "crashed", id, message: crashed });
      }
      return post({ type: "error", id, error: errorToData(e) });
    }
  }

  return (request) => {
    queue = queue.then(() => handle(request));
    return queue;
  };
}
