// embind layer: converts between JS values and core types and delegates; no logic lives here
// (DESIGN.md: manifold's bindings.cpp idiom). Raw functions carry a leading underscore; the
// friendly API is wasm/src/index.js. Fallible calls return {code, message, ...payload} and never
// throw; arrays are copied out of wasm memory (.slice()) so callers never hold live views.
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <string>
#include <vector>

#include "bodyfit/mesh_codec.h"
#include "bodyfit/status.h"

namespace {

using emscripten::val;

constexpr const char* kVersion = "0.1.0";

template <typename T>
val copyOut(const std::vector<T>& v) {
  return val(emscripten::typed_memory_view(v.size(), v.data())).call<val>("slice");
}

val statusObject(const bodyfit::Status& status) {
  val out = val::object();
  out.set("code", std::string(bodyfit::errorCodeName(status.code())));
  out.set("message", status.message());
  return out;
}

val meshObject(const bodyfit::Mesh& mesh) {
  val out = statusObject(bodyfit::Status::ok());
  out.set("positions", copyOut(mesh.positions));
  out.set("indices", copyOut(mesh.indices));
  return out;
}

// bytes: a Uint8Array (the JS layer checks the type before calling).
val decodeMesh(const val& bytes) {
  const std::vector<uint8_t> data = emscripten::convertJSArrayToNumberVector<uint8_t>(bytes);
  const bodyfit::Result<bodyfit::Mesh> mesh = bodyfit::decodeMesh(data.data(), data.size());
  return mesh.isOk() ? meshObject(mesh.value()) : statusObject(mesh.status());
}

// Every error code name, in enum order: the JS layer's code union is tested against it.
val errorCodes() {
  val names = val::array();
  for (int c = 0; c <= static_cast<int>(bodyfit::kLastErrorCode); ++c)
    names.call<void>("push",
                     std::string(bodyfit::errorCodeName(static_cast<bodyfit::ErrorCode>(c))));
  return names;
}

std::string version() { return kVersion; }

}  // namespace

EMSCRIPTEN_BINDINGS(bodyfit) {
  emscripten::function("_decodeMesh", &decodeMesh);
  emscripten::function("_errorCodes", &errorCodes);
  emscripten::function("_version", &version);
}
