// The worker script (package export `bodyfit/worker`): runs the module off the main thread and
// speaks the protocol of index.d.ts (WorkerRequest / WorkerResponse). Works as a DOM module
// worker and as a node:worker_threads worker (no top-level await, so bundlers may emit it in
// any format).
import { createWorkerHandler } from "./worker_handler.js";

function serve(port) {
  const onMessage = createWorkerHandler((message, transfer) => port.postMessage(message, transfer));
  return onMessage;
}

const inDomWorker =
  typeof WorkerGlobalScope !== "undefined" && globalThis instanceof WorkerGlobalScope;
if (inDomWorker) {
  const onMessage = serve(self);
  self.onmessage = (event) => onMessage(event.data);
} else {
  // A computed specifier keeps bundlers from resolving the node builtin for the web.
  const threads = "node:worker_threads";
  import(/* @vite-ignore */ threads).then(({ parentPort }) => {
    if (!parentPort) throw new Error("bodyfit/worker must run in a worker");
    const onMessage = serve(parentPort);
    parentPort.on("message", onMessage);
  });
}
