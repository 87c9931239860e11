// embind layer of the size recommendation (bodyfit/sizing.h), beside bindings.cpp and in the same
// idiom: conversions only, fallible calls return {code, message, ...payload} and never throw, the
// friendly API and the argument checks live in wasm/src/sizing.js. Two long-lived handles, both
// made here and deleted by JS: _Sizing (a sizing model) and _SizeChart (a chart as the engine read
// it; it does not hold on to the sizing model that parsed it). A recommendation crosses as the one
// JSON text the CLI prints (recommendationToJson), parsed in JS.
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "bodyfit/model.h"
#include "bodyfit/sizing.h"
#include "bodyfit/status.h"

// Not an anonymous namespace: bindings.cpp's _Model._sizing calls sizingOfShapeModel.
namespace bodyfit_wasm {

using emscripten::val;

namespace {

val statusObject(const bodyfit::Status& status) {
  val out = val::object();
  out.set("code", std::string(bodyfit::errorCodeName(status.code())));
  out.set("message", status.message());
  return out;
}

val okObject() { return statusObject(bodyfit::Status::ok()); }

}  // namespace

// A parsed size chart. JS: the `chart` of _Sizing._parseChart, delete() when done.
class SizeChartHandle {
 public:
  explicit SizeChartHandle(bodyfit::SizeChart chart) : chart_(std::move(chart)) {}
  const bodyfit::SizeChart& chart() const { return chart_; }

 private:
  bodyfit::SizeChart chart_;
};

// A sizing model. JS: the `sizing` of _loadSizingJson or _Model._sizing, delete() when done.
class SizingHandle {
 public:
  explicit SizingHandle(bodyfit::SizingModel model) : model_(std::move(model)) {}

  // {sex, measurements: [{name, unit, description, min, max, entrySd, askable, populationMean,
  //  populationSd}], provenance (JSON text)}.
  val info() const {
    val out = val::object();
    out.set("sex", model_.sex());
    val measurements = val::array();
    const auto& list = model_.measurements();
    for (std::size_t i = 0; i < list.size(); ++i) {
      const bodyfit::SizingMeasurement& m = list[i];
      const auto e = static_cast<Eigen::Index>(i);
      val entry = val::object();
      entry.set("name", m.name);
      entry.set("unit", m.unit);
      entry.set("description", m.description);
      entry.set("min", m.min);
      entry.set("max", m.max);
      entry.set("entrySd", m.entrySd);
      entry.set("askable", m.askable);
      entry.set("populationMean", model_.mean()[e]);
      entry.set("populationSd", std::sqrt(model_.covariance()(e, e)));
      measurements.call<void>("push", entry);
    }
    out.set("measurements", measurements);
    out.set("provenance", model_.provenanceJson());
    return out;
  }

#ifndef BODYFIT_SIZING_ONLY
  // The `bodyfit-sizing/1` text of this model (SizingModel::toJson). Not in the sizing-only
  // module: the advisor never writes a sizing file, and the writer is a fifth of its code.
  std::string toJson() const { return model_.toJson(); }
#endif

  // {code, message} or Ok with chart (a _SizeChart) and info (sizeChartToJson's text).
  val parseChart(const std::string& text) const {
    auto chart = bodyfit::parseSizeChart(text, model_);
    if (!chart.isOk()) return statusObject(chart.status());
    val out = okObject();
    out.set("info", bodyfit::sizeChartToJson(chart.value()));
    out.set("chart", val(SizeChartHandle(std::move(chart).value())));
    return out;
  }

  // names: string[]; values: numbers of the same length; fit: tight | regular | loose; inStock:
  // string[] (empty: every size); entrySd < 0 keeps each measurement's own (all checked in JS).
  // {code, message} or Ok with json (recommendationToJson's text).
  val recommend(const SizeChartHandle& chart, const val& names, const val& values,
                const std::string& fit, const val& inStock, double entrySd, bool askNext) const {
    const auto keys = emscripten::vecFromJSArray<std::string>(names);
    const auto numbers = emscripten::convertJSArrayToNumberVector<double>(values);
    bodyfit::SizeRequest request;
    for (std::size_t i = 0; i < keys.size() && i < numbers.size(); ++i)
      request.entered[keys[i]] = numbers[i];
    const auto preference = bodyfit::parseFitPreference(fit);
    if (!preference.isOk()) return statusObject(preference.status());
    request.fit = preference.value();
    request.inStock = emscripten::vecFromJSArray<std::string>(inStock);
    request.entrySdOverride = entrySd;
    request.askNext = askNext;
    const auto recommendation = bodyfit::recommendSize(model_, chart.chart(), request);
    if (!recommendation.isOk()) return statusObject(recommendation.status());
    val out = okObject();
    out.set("json", bodyfit::recommendationToJson(recommendation.value()));
    return out;
  }

 private:
  bodyfit::SizingModel model_;
};

namespace {

val sizingObject(bodyfit::Result<bodyfit::SizingModel> model) {
  if (!model.isOk()) return statusObject(model.status());
  val out = okObject();
  out.set("sizing", val(SizingHandle(std::move(model).value())));
  return out;
}

// {code, message} or Ok with sizing (a _Sizing), from `bodyfit-sizing/1` text.
val loadSizingJson(const std::string& text) {
  return sizingObject(bodyfit::SizingModel::fromJson(text));
}

}  // namespace

#ifndef BODYFIT_SIZING_ONLY
// The sizing model of a loaded mesh model: {code, message} or Ok with sizing (a _Sizing). Not in
// the sizing-only module (bodyfit_sizing.mjs), which must not pull in the mesh model's code.
val sizingOfShapeModel(const bodyfit::ShapeModel& model) {
  return sizingObject(bodyfit::sizingModelFromShapeModel(model));
}
#endif

}  // namespace bodyfit_wasm

EMSCRIPTEN_BINDINGS(bodyfit_sizing) {
  using bodyfit_wasm::SizeChartHandle;
  using bodyfit_wasm::SizingHandle;
  emscripten::function("_loadSizingJson", &bodyfit_wasm::loadSizingJson);
  emscripten::class_<SizingHandle>("_Sizing")
      .function("_info", &SizingHandle::info)
#ifndef BODYFIT_SIZING_ONLY
      .function("_toJson", &SizingHandle::toJson)
#endif
      .function("_parseChart", &SizingHandle::parseChart)
      .function("_recommend", &SizingHandle::recommend);
  emscripten::class_<SizeChartHandle>("_SizeChart");
}
