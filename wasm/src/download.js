// A model download that reports its bytes as they arrive, and where in them a packed model file
// (docs/model-format.md) first holds a useful linear body. Used by the worker (worker_handler.js)
// for progressive loading; the core checks everything again when it loads the bytes.
import { BodyfitError } from "./errors.js";
import { readSource } from "./args.js";

/** Share of the variance the leading components of a preview carry (the rest refines it). */
const kPreviewVariance = 0.97;

/**
 * From a file's first bytes: {fileBytes, previewBytes} once its header has arrived (previewBytes:
 * where the leading components carrying kPreviewVariance of the variance end; null for a file
 * that is not packed), else null. Malformed headers give null: the core reports them.
 */
export function previewPoint(bytes) {
  if (bytes.length < 16) return null;
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const headerBytes = view.getUint32(12, true);
  const dataStart = ((16 + headerBytes + 3) & ~3) + 4;
  if (bytes.length < dataStart) return null;
  let header;
  try {
    header = JSON.parse(new TextDecoder().decode(bytes.subarray(16, 16 + headerBytes)));
  } catch {
    return null;
  }
  const arrays = Array.isArray(header?.arrays) ? header.arrays : [];
  const last = arrays.at(-1);
  if (!last) return null;
  const fileBytes = dataStart + ((last.offset + last.bytes + 3) & ~3) + 4;
  const basis = arrays.find((a) => a.name === "basis");
  if (!Array.isArray(basis?.chunks) || !Array.isArray(header.explained_variance))
    return { fileBytes, previewBytes: null };
  const total = header.explained_variance.reduce((a, b) => a + b, 0);
  let explained = 0,
    component = 0,
    end = dataStart + basis.offset;
  for (const chunk of basis.chunks) {
    for (let i = 0; i < chunk.components; i++) explained += header.explained_variance[component++];
    end += chunk.bytes;
    if (explained >= kPreviewVariance * total) break;
  }
  return { fileBytes, previewBytes: end };
}

/**
 * Starts downloading `url`. `.done` resolves to all its bytes; `.bytes` is what has arrived;
 * `listen(callback)` calls callback() now and each time more arrives. Sources that are not
 * http(s) URLs (node paths, file: URLs) arrive in one piece.
 */
export function startDownload(url) {
  const listeners = new Set();
  const download = {
    bytes: new Uint8Array(0),
    complete: false,
    listen(callback) {
      listeners.add(callback);
      callback();
      return () => listeners.delete(callback);
    },
  };
  const notify = () => listeners.forEach((callback) => callback());
  download.done = (async () => {
    let buffer;
    if (!/^https?:/.test(String(url)) || typeof fetch !== "function") {
      buffer = await readSource(url);
    } else {
      let response;
      try {
        response = await fetch(url);
      } catch (e) {
        throw new BodyfitError("Io", `cannot fetch model ${url}: ${e.message}`);
      }
      if (!response.ok)
        throw new BodyfitError("Io", `cannot fetch model ${url}: HTTP ${response.status}`);
      buffer = await readStream(response, (bytes) => {
        download.bytes = bytes;
        notify();
      });
    }
    download.bytes = buffer;
    download.complete = true;
    notify();
    return buffer;
  })();
  download.done.catch(() => {}); // reported to the loadModel that claims it
  return download;
}

// All of a response's body, calling onBytes(bytesSoFar) as it arrives (a view that the next
// chunk may replace: copy what must be kept).
async function readStream(response, onBytes) {
  if (!response.body?.getReader) return new Uint8Array(await response.arrayBuffer());
  const reader = response.body.getReader();
  let buffer = new Uint8Array(Number(response.headers.get("content-length")) || 1 << 20);
  let length = 0;
  try {
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      if (length + value.length > buffer.length) {
        const grown = new Uint8Array(Math.max(2 * buffer.length, length + value.length));
        grown.set(buffer.subarray(0, length));
        buffer = grown;
      }
      buffer.set(value, length);
      length += value.length;
      onBytes(buffer.subarray(0, length));
    }
  } catch (e) {
    throw new BodyfitError("Io", `the model download broke off: ${e.message}`);
  }
  return buffer.slice(0, length);
}
