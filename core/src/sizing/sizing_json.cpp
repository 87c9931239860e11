// The JSON shapes of a recommendation and a chart: one writer for the CLI and the JS API.
#include <cmath>
#include <nlohmann/json.hpp>

#include "bodyfit/sizing.h"

namespace bodyfit {
namespace {

using ordered_json = nlohmann::ordered_json;

// Divides by a power of ten (exact) rather than multiplying by a step (0.053 would print as
// 0.053000000000000005).
double rounded(double v, double perUnit) { return std::round(v * perUnit) / perUnit; }
double mm(double v) { return rounded(v, 100); }

ordered_json end(const std::optional<double>& v) {
  return v ? ordered_json(mm(*v)) : ordered_json();
}

ordered_json interval(const BodyInterval& v) {
  ordered_json j;
  j["lo"] = end(v.lo);
  j["hi"] = end(v.hi);
  return j;
}

ordered_json zone(const ZoneFit& z) {
  ordered_json j;
  j["measurement"] = z.measurement;
  j["entered"] = z.entered;
  j["predicted"] = mm(z.predicted);
  j["sd"] = mm(z.sd);
  j["interval"] = interval(z.interval);
  j["insideProbability"] = rounded(z.insideProbability, 1e4);
  j["level"] = fitLevelName(z.level);
  j["ease"] = end(z.ease);
  return j;
}

}  // namespace

std::string recommendationToJson(const Recommendation& r) {
  auto label = [&r](int i) {
    return i < 0 ? ordered_json() : ordered_json(r.sizes[static_cast<std::size_t>(i)].label);
  };
  ordered_json j;
  j["best"] = label(r.best);
  j["runnerUp"] = label(r.runnerUp);
  j["between"] = r.between;
  j["decidingZone"] = r.decidingZone.empty() ? ordered_json() : ordered_json(r.decidingZone);
  if (r.noFit.noSizeFits) {
    j["noSizeFits"] = {{"end", r.noFit.end}, {"zone", r.noFit.zone}, {"byMm", mm(r.noFit.byMm)}};
  } else {
    j["noSizeFits"] = nullptr;
  }
  ordered_json sizes = ordered_json::array();
  for (const SizeFit& s : r.sizes) {
    ordered_json e;
    e["label"] = s.label;
    e["probability"] = rounded(s.probability, 1e4);
    e["inStock"] = s.inStock;
    e["zones"] = ordered_json::array();
    for (const ZoneFit& z : s.zones) e["zones"].push_back(zone(z));
    sizes.push_back(std::move(e));
  }
  j["sizes"] = std::move(sizes);
  ordered_json ask = ordered_json::array();
  for (const AskNext& a : r.askNext)
    ask.push_back({{"measurement", a.measurement},
                   {"expectedTopProbability", rounded(a.expectedTopProbability, 1e4)}});
  j["askNext"] = std::move(ask);
  ordered_json posterior = ordered_json::object();
  for (std::size_t i = 0; i < r.names.size(); ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    posterior[r.names[i]] = {{"mean", mm(r.posteriorMean[e])}, {"sd", mm(r.posteriorSd[e])}};
  }
  j["posterior"] = std::move(posterior);
  return j.dump();
}

std::string sizeChartToJson(const SizeChart& chart) {
  ordered_json j;
  j["name"] = chart.name;
  j["garment"] = chart.garment;
  j["sex"] = chart.sex;
  j["sizeSystem"] = chart.sizeSystem;
  j["sizeGroup"] = chart.sizeGroup;
  j["unit"] = chart.sourceUnit;
  j["primary"] = chart.dimensions[static_cast<std::size_t>(chart.primary)].measurement;
  ordered_json dims = ordered_json::array();
  for (const ChartDimension& d : chart.dimensions)
    dims.push_back({{"measurement", d.measurement},
                    {"role", d.role == DimensionRole::kPrimary ? "primary" : "secondary"},
                    {"weight", d.weight},
                    {"definitionNote", d.definitionNote}});
  j["dimensions"] = std::move(dims);
  ordered_json sizes = ordered_json::array();
  for (const ChartSize& s : chart.sizes) {
    ordered_json body = ordered_json::object(), garment = ordered_json::object();
    for (std::size_t d = 0; d < chart.dimensions.size(); ++d) {
      const std::string& name = chart.dimensions[d].measurement;
      if (s.body[d].lo || s.body[d].hi) body[name] = interval(s.body[d]);
      if (s.garment[d]) garment[name] = mm(*s.garment[d]);
    }
    sizes.push_back(
        {{"label", s.label}, {"body", body}, {"garment", garment}, {"stretch", s.stretch}});
  }
  j["sizes"] = std::move(sizes);
  return j.dump();
}

}  // namespace bodyfit
