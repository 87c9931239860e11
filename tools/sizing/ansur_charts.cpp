#include "sizing/ansur_charts.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "ansur/ansur_stats.h"

namespace bodyfit::sizing_tools {
namespace {

using ordered_json = nlohmann::ordered_json;

constexpr double kStepMm = 40;  // ISO 8559-3's usual girth interval

// Linear interpolation between order statistics (the percentile rule of ansur_stats.h).
double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double at = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(at));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

double cm(double mm) { return std::round(mm) / 10.0; }  // 0.1 cm

}  // namespace

Result<SubjectHalves> readSubjectHalves(const std::string& folder, const std::string& sex) {
  const char* file = nullptr;
  for (const ansur::SourceFile& s : ansur::kSourceFiles)
    if (sex == s.sex) file = s.fileName;
  if (!file) return Status(ErrorCode::kInvalidArgument, "sex must be female or male, not " + sex);
  BODYFIT_ASSIGN_OR_RETURN(const ansur::AnsurSample sample,
                           ansur::readAnsur((std::filesystem::path(folder) / file).string()));
  SubjectHalves halves;
  for (std::size_t r = 0; r < sample.values.size(); ++r) {
    Subject s;
    s.row = r;
    for (std::size_t v = 0; v < ansur::kVariables.size(); ++v)
      if (sample.values[r][v] && std::string(ansur::kVariables[v].name) != "age")
        s.values[ansur::kVariables[v].name] = *sample.values[r][v];
    (r % 2 == 0 ? halves.build : halves.evaluation).push_back(std::move(s));
  }
  return halves;
}

const std::vector<ChartSpec>& ansurChartSpecs() {
  static const std::vector<ChartSpec> specs = {
      {"womens-tops.json",
       "Women's tops (ISO 8559-3 style, ANSUR II)",
       "top",
       "female",
       "chest_circumference",
       3,
       {{"waist_circumference", 1}, {"hip_circumference", 1}}},
      {"womens-trousers.json",
       "Women's trousers (ISO 8559-3 style, ANSUR II)",
       "trousers",
       "female",
       "waist_circumference",
       3,
       {{"hip_circumference", 1}}},
      {"mens-shirts.json",
       "Men's shirts (ISO 8559-3 style, ANSUR II)",
       "shirt",
       "male",
       "chest_circumference",
       3,
       {{"neck_circumference", 1}, {"waist_circumference", 1}}},
      {"mens-trousers.json",
       "Men's trousers (ISO 8559-3 style, ANSUR II)",
       "trousers",
       "male",
       "waist_circumference",
       3,
       {{"hip_circumference", 1}}},
  };
  return specs;
}

Result<std::string> buildChart(const ChartSpec& spec, const std::vector<Subject>& build) {
  std::vector<double> primary;
  for (const Subject& s : build)
    if (auto it = s.values.find(spec.primary); it != s.values.end()) primary.push_back(it->second);
  if (primary.size() < 10)
    return Status(ErrorCode::kInvalidArgument,
                  std::string("too few subjects with ") + spec.primary);
  const double first = std::floor(percentile(primary, 0.01) / kStepMm) * kStepMm;
  const double last = std::ceil(percentile(primary, 0.99) / kStepMm) * kStepMm;

  // Each secondary's regression on the primary (least squares over subjects with both).
  struct Line {
    double intercept, slope;
  };
  std::vector<Line> lines;
  for (const auto& [name, weight] : spec.secondaries) {
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const Subject& s : build) {
      auto x = s.values.find(spec.primary), y = s.values.find(name);
      if (x == s.values.end() || y == s.values.end()) continue;
      n += 1, sx += x->second, sy += y->second;
      sxx += x->second * x->second, sxy += x->second * y->second;
    }
    if (n < 10)
      return Status(ErrorCode::kInvalidArgument, std::string("too few subjects with ") + name);
    const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    lines.push_back({(sy - slope * sx) / n, slope});
  }

  ordered_json chart;
  chart["format"] = "bodyfit-sizechart/1";
  chart["name"] = spec.name;
  chart["garment"] = spec.garment;
  chart["sex"] = spec.sex;
  chart["size_system"] = "ISO 8559-2";
  chart["size_group"] = "regular";
  chart["unit"] = "cm";
  chart["source"] =
      "bodyfit size-charts: ANSUR II (public domain), even rows of the " + std::string(spec.sex) +
      " file (" + std::to_string(build.size()) + " subjects); primary " + spec.primary +
      " in 4 cm intervals over its 1st-99th percentiles, secondaries 4 cm wide around their "
      "regression on the primary";
  ordered_json dims = ordered_json::array();
  dims.push_back(
      {{"measurement", spec.primary}, {"role", "primary"}, {"weight", spec.primaryWeight}});
  for (const auto& [name, weight] : spec.secondaries)
    dims.push_back({{"measurement", name}, {"role", "secondary"}, {"weight", weight}});
  chart["dimensions"] = std::move(dims);
  ordered_json sizes = ordered_json::array();
  for (double lo = first; lo < last; lo += kStepMm) {
    const double centre = lo + kStepMm / 2;
    ordered_json body;
    body[spec.primary] = {lo == first ? ordered_json() : ordered_json(cm(lo)),
                          lo + kStepMm >= last ? ordered_json() : ordered_json(cm(lo + kStepMm))};
    for (std::size_t k = 0; k < lines.size(); ++k) {
      const double mid = lines[k].intercept + lines[k].slope * centre;
      body[spec.secondaries[k].first] = {cm(mid - kStepMm / 2), cm(mid + kStepMm / 2)};
    }
    char label[16];
    std::snprintf(label, sizeof label, "%.0f", centre / 10);
    sizes.push_back({{"label", label}, {"body", std::move(body)}});
  }
  chart["sizes"] = std::move(sizes);
  return chart.dump(2) + "\n";
}

}  // namespace bodyfit::sizing_tools
