#!/usr/bin/env node
// A tiny dependency-free static file server for the built app (dist/).
//
//   node tools/serve.mjs [--dir dist] [--port 0] [--host 127.0.0.1]
//
// Prints exactly one line, `bodyfit app: http://127.0.0.1:PORT/`, once listening (port 0 picks a
// free port). Tests import startServer() instead of spawning a process.
//
// Caching (docs/deploying.md says the same for any static host): a file whose name carries its
// content hash (`name-HASH.ext`, as the build names everything but index.html, sw.js and the
// favicon) never changes, so it is sent `Cache-Control: public, max-age=31536000, immutable`;
// every other file `no-cache` with an ETag, so a return visit revalidates it with a 304. Where
// the build left a precompressed copy (`file.br`, `file.gz`) and the request accepts it, the copy
// is sent with its Content-Encoding.
import http from "node:http";
import fs from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";

const kMimeTypes = {
  ".html": "text/html; charset=utf-8",
  ".js": "text/javascript; charset=utf-8",
  ".mjs": "text/javascript; charset=utf-8",
  ".css": "text/css; charset=utf-8",
  ".json": "application/json; charset=utf-8",
  ".map": "application/json; charset=utf-8",
  ".svg": "image/svg+xml",
  ".png": "image/png",
  ".jpg": "image/jpeg",
  ".jpeg": "image/jpeg",
  ".ico": "image/x-icon",
  ".txt": "text/plain; charset=utf-8",
  ".wasm": "application/wasm",
  ".bfm": "application/octet-stream",
  ".bin": "application/octet-stream",
  ".glb": "model/gltf-binary",
  ".obj": "text/plain; charset=utf-8",
};

function mimeType(file) {
  return kMimeTypes[path.extname(file).toLowerCase()] ?? "application/octet-stream";
}

function sendText(res, status, text, headers = {}) {
  res.writeHead(status, { "Content-Type": "text/plain; charset=utf-8", ...headers });
  res.end(`${text}\n`);
}

// Maps a URL path onto a file under root, or returns null if it would leave root.
function resolveUnder(root, urlPath) {
  let decoded;
  try {
    decoded = decodeURIComponent(urlPath);
  } catch {
    return null;
  }
  if (decoded.includes("\0") || decoded.includes("\\")) return null;
  if (decoded.split("/").includes("..")) return null;
  const file = path.resolve(root, `.${path.posix.normalize(`/${decoded}`)}`);
  if (file !== root && !file.startsWith(root + path.sep)) return null;
  return file;
}

function handle(root, req, res, onResponse) {
  if (onResponse) {
    // Bytes of each response's body as sent (compressed when a copy was), for the benchmark.
    let bytes = 0;
    const write = res.write.bind(res);
    const end = res.end.bind(res);
    res.write = (chunk, ...rest) => ((bytes += chunk?.length ?? 0), write(chunk, ...rest));
    res.end = (chunk, ...rest) => {
      if (chunk && typeof chunk !== "function") bytes += chunk.length;
      onResponse({
        path: new URL(req.url, "http://localhost").pathname,
        status: res.statusCode,
        bytes,
      });
      return end(chunk, ...rest);
    };
  }
  if (req.method !== "GET" && req.method !== "HEAD") {
    sendText(res, 405, "Method Not Allowed", { Allow: "GET, HEAD" });
    return;
  }
  const url = new URL(req.url, "http://localhost");
  let file = resolveUnder(root, url.pathname);
  if (file === null) {
    sendText(res, 403, "Forbidden");
    return;
  }
  fs.stat(file, (err, stats) => {
    if (!err && stats.isDirectory()) {
      // A relative base ('./') needs the trailing slash, or assets resolve one level up.
      if (!url.pathname.endsWith("/")) {
        res.writeHead(301, { Location: `${url.pathname}/${url.search}` });
        res.end();
        return;
      }
      file = path.join(file, "index.html");
      fs.stat(file, (err2, stats2) => send(res, req, file, err2 ? null : stats2));
      return;
    }
    send(res, req, file, err ? null : stats);
  });
}

// A content-hashed name (the build's `[name]-[hash]`: 8 or more base64url characters).
const kHashedName = /-[A-Za-z0-9_-]{8,}\.[a-z0-9]+$/;

export function cacheControl(file) {
  return kHashedName.test(path.basename(file)) ? "public, max-age=31536000, immutable" : "no-cache";
}

// The precompressed copy to send for `file` given the request's Accept-Encoding, or null.
function precompressed(file, acceptEncoding) {
  const accepted = new Set(
    String(acceptEncoding ?? "")
      .split(",")
      .map((e) => e.split(";")[0].trim().toLowerCase()),
  );
  for (const [encoding, ext] of [
    ["br", ".br"],
    ["gzip", ".gz"],
  ]) {
    if (!accepted.has(encoding)) continue;
    try {
      const stats = fs.statSync(file + ext);
      if (stats.isFile()) return { encoding, file: file + ext, stats };
    } catch {
      // no such copy
    }
  }
  return null;
}

function send(res, req, file, stats) {
  if (stats === null || !stats.isFile()) {
    sendText(res, 404, "Not Found");
    return;
  }
  const copy = precompressed(file, req.headers["accept-encoding"]);
  // Each encoding is a different representation, so it has its own validator.
  const etag = `"${stats.size.toString(16)}-${Math.floor(stats.mtimeMs).toString(16)}${
    copy ? `-${copy.encoding}` : ""
  }"`;
  const headers = {
    "Content-Type": mimeType(file),
    "Cache-Control": cacheControl(file),
    ETag: etag,
    Vary: "Accept-Encoding",
    "X-Content-Type-Options": "nosniff",
  };
  if (req.headers["if-none-match"] === etag) {
    res.writeHead(304, headers);
    res.end();
    return;
  }
  if (copy) headers["Content-Encoding"] = copy.encoding;
  headers["Content-Length"] = (copy?.stats ?? stats).size;
  res.writeHead(200, headers);
  if (req.method === "HEAD") {
    res.end();
    return;
  }
  const stream = fs.createReadStream(copy?.file ?? file);
  stream.on("error", () => res.destroy());
  stream.pipe(res);
}

/**
 * Serves `dir` over HTTP. Resolves to `{ url, port, close() }` once listening; `close()` resolves
 * when the server has stopped (open keep-alive connections are closed too). `onResponse`, if
 * given, is called with {path, status, bytes} as each response ends (bytes: of its body).
 */
export function startServer({ dir = "dist", port = 0, host = "127.0.0.1", onResponse } = {}) {
  const root = path.resolve(dir);
  const server = http.createServer((req, res) => handle(root, req, res, onResponse));
  return new Promise((resolve, reject) => {
    server.once("error", reject);
    server.listen(port, host, () => {
      server.off("error", reject);
      const actualPort = server.address().port;
      const urlHost = host.includes(":") ? `[${host}]` : host;
      resolve({
        url: `http://${urlHost}:${actualPort}/`,
        port: actualPort,
        close: () =>
          new Promise((done) => {
            server.close(() => done());
            server.closeAllConnections();
          }),
      });
    });
  });
}

function parseArgs(argv) {
  const options = { dir: "dist", port: 0, host: "127.0.0.1" };
  for (let i = 0; i < argv.length; i++) {
    const arg = argv[i];
    const value = argv[i + 1];
    if (arg === "--dir" && value !== undefined) options.dir = argv[++i];
    else if (arg === "--port" && value !== undefined) options.port = Number(argv[++i]);
    else if (arg === "--host" && value !== undefined) options.host = argv[++i];
    else throw new Error(`unknown argument: ${arg} (usage: --dir D --port P [--host H])`);
  }
  if (!Number.isInteger(options.port) || options.port < 0 || options.port > 65535) {
    throw new Error(`--port must be an integer in 0..65535`);
  }
  return options;
}

async function main() {
  let options;
  try {
    options = parseArgs(process.argv.slice(2));
  } catch (err) {
    console.error(`serve: ${err.message}`);
    process.exit(2);
  }
  if (!fs.existsSync(path.join(options.dir, "index.html"))) {
    console.error(`serve: ${path.resolve(options.dir)}/index.html not found (run npm run build)`);
    process.exit(1);
  }
  const server = await startServer(options);
  console.log(`bodyfit app: ${server.url}`);
  const stop = () => server.close().then(() => process.exit(0));
  process.on("SIGINT", stop);
  process.on("SIGTERM", stop);
}

if (process.argv[1] && import.meta.url === pathToFileURL(path.resolve(process.argv[1])).href) {
  main().catch((err) => {
    console.error(`serve: ${err.message}`);
    process.exit(1);
  });
}
