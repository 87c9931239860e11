// embind layer: converts between JS values and core types and delegates; no logic lives here
// (docs/design.md §4, manifold's idiom). Raw names carry a leading underscore; the friendly
// API, the argument checks and the error class live in wasm/src/index.js. Fallible calls return
// {code, message, ...payload} and never throw; arrays are copied out of wasm memory (.slice()) so
// callers never hold live views. The one long-lived handle is _Model (JS calls delete()).
#include <emscripten/bind.h>
#include <emscripten/heap.h>
#include <emscripten/val.h>
#include <malloc.h>

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bodyfit/estimate.h"
#include "bodyfit/explain.h"
#include "bodyfit/measure.h"
#include "bodyfit/mesh_codec.h"
#include "bodyfit/model.h"
#include "bodyfit/status.h"

namespace bodyfit_wasm {
emscripten::val sizingOfShapeModel(const bodyfit::ShapeModel& model);  // sizing_bindings.cpp
}

namespace {

using emscripten::val;

constexpr const char* kVersion = BODYFIT_WASM_VERSION;  // wasm/package.json's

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

val okObject() { return statusObject(bodyfit::Status::ok()); }

val xyz(const Eigen::Vector3d& p) {
  val out = val::array();
  for (int i = 0; i < 3; ++i) out.call<void>("push", p[i]);
  return out;
}

val meshObject(const bodyfit::Mesh& mesh) {
  val out = okObject();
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

val measurementInfoObject(const bodyfit::MeasurementInfo& m, int index) {
  val out = val::object();
  out.set("name", m.name);
  out.set("index", index);
  out.set("kind", std::string(bodyfit::measurementKindName(m.kind)));
  out.set("description", m.description);
  out.set("unit", m.unit);
  out.set("allowance", m.allowance);
  out.set("populationMean", m.populationMean);
  out.set("populationSd", m.populationSd);
  out.set("min", m.min);
  out.set("max", m.max);
  return out;
}

val explainObject(const bodyfit::MeasurementDefinition& d, const bodyfit::MeasurementResult& r) {
  std::vector<float> points;
  for (const Eigen::Vector3d& p : r.explain.points)
    for (int i = 0; i < 3; ++i) points.push_back(static_cast<float>(p[i]));
  const bool girth = d.kind == bodyfit::MeasurementKind::kGirth;
  val out = val::object();
  out.set("name", d.name);
  out.set("kind", std::string(bodyfit::measurementKindName(d.kind)));
  out.set("value", r.value);
  out.set("points", copyOut(points));
  out.set("closed", girth);
  if (girth) {
    val plane = val::object();
    plane.set("origin", xyz(r.explain.planeOrigin));
    plane.set("normal", xyz(r.explain.planeNormal));
    out.set("plane", plane);
  } else {
    out.set("plane", val::null());
  }
  return out;
}

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// A loaded shape model with what every estimate reuses. JS: new _Model(), then _load(bytes).
class Model {
 public:
  // {code, message}; on Ok the model is ready.
  val load(const val& bytes) {
    const std::size_t size = bytes["length"].as<std::size_t>();
    // Not convertJSArrayToNumberVector: its vector zero-fills the 3.5 MB before the copy, and a
    // first load runs that fill in V8's baseline code.
    const std::unique_ptr<uint8_t[]> data(new uint8_t[size]);
    val(emscripten::typed_memory_view(size, data.get())).call<void>("set", bytes);
    auto model = bodyfit::ShapeModel::fromBytes(data.get(), size);
    if (!model.isOk()) return statusObject(model.status());
    return adopt(std::move(model).value());
  }

  // The model of a prefix of a packed file still arriving (ShapeModel::fromPrefix): ok with
  // fileBytes, the whole file's size; ModelFormat "incomplete" until it holds a component.
  val loadPrefix(const val& bytes) {
    const std::size_t size = bytes["length"].as<std::size_t>();
    const std::unique_ptr<uint8_t[]> data(new uint8_t[size]);
    val(emscripten::typed_memory_view(size, data.get())).call<void>("set", bytes);
    auto prefix = bodyfit::ShapeModel::fromPrefix(data.get(), size);
    if (!prefix.isOk()) return statusObject(prefix.status());
    const std::size_t fileBytes = prefix.value().fileBytes;
    val out = adopt(std::move(prefix.value().model));
    out.set("fileBytes", fileBytes);
    return out;
  }

  val adopt(bodyfit::ShapeModel model) {
    auto estimator = bodyfit::Estimator::create(std::move(model));  // no 24 MB copy
    if (!estimator.isOk()) return statusObject(estimator.status());
    estimator_.emplace(std::move(estimator).value());
    explainer_.emplace(bodyfit::Explainer::create(estimator_->measurer()));
    return okObject();
  }

  // {sex, measurementNames, measurements, vertexCount, triangleCount, faces, components,
  //  meanPositions, meanNormals}.
  val info() const {
    const bodyfit::ShapeModel& model = estimator_->model();
    val out = val::object();
    out.set("sex", bodyfit::modelSex(model));
    val names = val::array();
    for (const std::string& n : model.measurementNames()) names.call<void>("push", n);
    out.set("measurementNames", names);
    val measurements = val::array();
    const std::vector<bodyfit::MeasurementInfo> infos = bodyfit::describeMeasurements(model);
    for (std::size_t i = 0; i < infos.size(); ++i)
      measurements.call<void>("push", measurementInfoObject(infos[i], static_cast<int>(i)));
    out.set("measurements", measurements);
    out.set("vertexCount", model.vertexCount());
    out.set("triangleCount", model.triangleCount());
    out.set("faces", copyOut(model.faces()));
    out.set("components", model.components());
    const bodyfit::Mesh mean = model.meanMesh();
    out.set("meanPositions", copyOut(mean.positions));
    out.set("meanNormals", copyOut(bodyfit::vertexNormals(mean)));
    out.set("rig", rigObject(model, mean));
    return out;
  }

  // The model's rig (bodyfit/rig.h) as {bones, parents, skinJoints, skinWeights, meanJoints}, or
  // null when the model has none.
  static val rigObject(const bodyfit::ShapeModel& model, const bodyfit::Mesh& mean) {
    const bodyfit::Rig* rig = model.rig();
    if (!rig) return val::null();
    val out = val::object();
    val bones = val::array(), parents = val::array();
    for (std::size_t b = 0; b < rig->boneCount(); ++b) {
      bones.call<void>("push", rig->boneNames[b]);
      parents.call<void>("push", rig->parents[b]);
    }
    out.set("bones", bones);
    out.set("parents", parents);
    out.set("skinJoints", copyOut(rig->skinJoints));
    out.set("skinWeights", copyOut(rig->skinWeights));
    out.set("meanJoints", copyOut(bodyfit::regressJoints(*rig, mean.positions)));
    return out;
  }

  // The rig's joints of any body of the model's topology (Float32Array xyz in mm): for bodies
  // not from estimate() (a loaded or edited mesh). {code, message} when there is no rig.
  val joints(const val& positions) const {
    const bodyfit::Rig* rig = estimator_->model().rig();
    if (!rig)
      return statusObject(
          bodyfit::Status(bodyfit::ErrorCode::kInvalidArgument,
                          "this model has no rig (add one with bodyfit rig-model)"));
    const std::size_t n = positions["length"].as<std::size_t>();
    if (n != 3 * estimator_->model().vertexCount())
      return statusObject(bodyfit::Status(bodyfit::ErrorCode::kInvalidArgument,
                                          "positions has " + std::to_string(n) +
                                              " values, expected 3 × " +
                                              std::to_string(estimator_->model().vertexCount())));
    std::vector<float> p(n);
    val(emscripten::typed_memory_view(n, p.data())).call<void>("set", positions);
    val out = okObject();
    out.set("joints", copyOut(bodyfit::regressJoints(*rig, p)));
    return out;
  }

  // names: string[]; values: Float64Array of the same length (checked in JS); timeBudgetMs 0 for
  // none. {code, message} or Ok with positions, normals, requested, achieved, predicted, explain,
  // timings, warnings, converged, iterations.
  val estimate(const val& names, const val& values, const std::string& stages, bool explain,
               double timeBudgetMs) const {
    const auto start = std::chrono::steady_clock::now();
    const auto keys = emscripten::vecFromJSArray<std::string>(names);
    const auto numbers = emscripten::convertJSArrayToNumberVector<double>(values);
    bodyfit::MeasurementValues measurements;
    for (std::size_t i = 0; i < keys.size() && i < numbers.size(); ++i)
      measurements[keys[i]] = numbers[i];
    const auto parsedStages = bodyfit::parseStages(stages);
    if (!parsedStages.isOk()) return statusObject(parsedStages.status());
    bodyfit::EstimateOptions options;
    options.stages = parsedStages.value();
    options.timeBudgetMs = timeBudgetMs;
    const auto result = estimator_->estimate(measurements, options);
    if (!result.isOk()) return statusObject(result.status());
    const bodyfit::Estimate& e = result.value();

    val out = okObject();
    out.set("positions", copyOut(e.mesh.positions));
    out.set("joints", e.joints.empty() ? val::null() : copyOut(e.joints));
    val requested = val::object(), achieved = val::object(), predicted = val::object();
    for (const auto& [name, value] : e.requested) requested.set(name, value);
    for (const auto& [name, value] : e.achieved) achieved.set(name, value);
    for (const auto& [name, p] : e.predicted) {
      val prediction = val::object();
      prediction.set("mean", p.mean);
      prediction.set("sd", p.sd);
      predicted.set(name, prediction);
    }
    out.set("requested", requested);
    out.set("achieved", achieved);
    out.set("predicted", predicted);
    val warnings = val::array();
    for (const std::string& w : e.warnings) warnings.call<void>("push", w);

    const auto explainStart = std::chrono::steady_clock::now();
    out.set("normals", copyOut(bodyfit::vertexNormals(e.mesh)));
    val explained = val::object();
    if (explain) {
      const auto geometry = explainer_->explain(e.mesh);
      if (geometry.isOk()) {
        const auto& definitions = estimator_->model().definitions().measurements;
        for (std::size_t i = 0; i < definitions.size(); ++i)
          explained.set(definitions[i].name, explainObject(definitions[i], geometry.value()[i]));
      } else {
        warnings.call<void>("push", "no explain geometry: " + geometry.status().message());
      }
    }
    out.set("explain", explained);
    val timings = val::object();
    timings.set("linear", e.timings.linearMs);
    timings.set("pca", e.timings.pcaMs);
    timings.set("full", e.timings.fullMs);
    timings.set("measure", e.timings.measureMs);
    timings.set("prepare", e.timings.prepareMs);
    timings.set("explain", msSince(explainStart));
    timings.set("total", msSince(start));
    out.set("timings", timings);
    out.set("warnings", warnings);
    out.set("converged", e.converged);
    val iterations = val::object();
    iterations.set("pca", e.pcaIterations);
    iterations.set("full", e.refineIterations);
    out.set("iterations", iterations);
    return out;
  }

  // {code, message} or Ok with sizing: a _Sizing of this model (sizing_bindings.cpp).
  val sizing() const { return bodyfit_wasm::sizingOfShapeModel(estimator_->model()); }

 private:
  std::optional<bodyfit::Estimator> estimator_;
  std::optional<bodyfit::Explainer> explainer_;
};

// Every error code name, in enum order: the JS layer's code union is tested against it.
val errorCodes() {
  val names = val::array();
  for (int c = 0; c <= static_cast<int>(bodyfit::kLastErrorCode); ++c)
    names.call<void>("push",
                     std::string(bodyfit::errorCodeName(static_cast<bodyfit::ErrorCode>(c))));
  return names;
}

// {heapBytes, allocatedBytes}: the linear memory size and what malloc holds in it (leak tests).
val memory() {
  val out = val::object();
  out.set("heapBytes", emscripten_get_heap_size());
  out.set("allocatedBytes", mallinfo().uordblks);
  return out;
}

std::string version() { return kVersion; }

// The worker's crash-restart test hook: a trap is a WebAssembly.RuntimeError, as a real crash.
void trapForTesting() { __builtin_trap(); }

}  // namespace

EMSCRIPTEN_BINDINGS(bodyfit) {
  emscripten::function("_decodeMesh", &decodeMesh);
  emscripten::function("_errorCodes", &errorCodes);
  emscripten::function("_memory", &memory);
  emscripten::function("_version", &version);
  emscripten::function("_trapForTesting", &trapForTesting);
  emscripten::class_<Model>("_Model")
      .constructor<>()
      .function("_load", &Model::load)
      .function("_loadPrefix", &Model::loadPrefix)
      .function("_info", &Model::info)
      .function("_estimate", &Model::estimate)
      .function("_joints", &Model::joints)
      .function("_sizing", &Model::sizing);
}
