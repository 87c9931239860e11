// A sizing model from a mesh model: what a recommendation needs and nothing of the mesh.
#include <cmath>
#include <nlohmann/json.hpp>

#include "bodyfit/model.h"
#include "bodyfit/sizing.h"

namespace bodyfit {
namespace {

// SDs of a shopper's own entry. Stature and body mass: the robust SD (1.4826 × MAD) of ANSUR II's
// self-reported height and weight against the measured ones, 16–18 mm and 1.8–2.1 kg by sex
// (docs/size-recommendation.md). Girths and lengths taken at home: assumed 15 and 10 mm.
constexpr double kStatureSd = 17, kBodyMassSd = 2.0, kGirthSd = 15, kLengthSd = 10;

// What a shopper can measure on themselves with a tape, without help: the ask-next candidates.
constexpr const char* kAskable[] = {
    "chest_circumference", "waist_circumference", "hip_circumference", "neck_circumference",
    "thigh_circumference", "crotch_height",       "arm_length"};

double entrySd(const MeasurementDefinition& d) {
  if (d.name == "stature") return kStatureSd;
  if (d.kind == MeasurementKind::kVolume) return kBodyMassSd;
  return d.kind == MeasurementKind::kGirth ? kGirthSd : kLengthSd;
}

// 6 significant digits: what the file keeps, so a sizing file and the model it came from agree.
double round6(double v) {
  if (v == 0 || !std::isfinite(v)) return v;
  const double scale = std::pow(10.0, 5 - std::floor(std::log10(std::fabs(v))));
  return std::round(v * scale) / scale;
}

}  // namespace

Result<SizingModel> sizingModelFromShapeModel(const ShapeModel& model, const std::string& sex) {
  std::string chosen = sex;
  nlohmann::json provenance = nlohmann::json::parse(model.provenanceJson(), nullptr, false);
  if (chosen.empty() && provenance.is_object() && provenance.contains("sex") &&
      provenance["sex"].is_string())
    chosen = provenance["sex"].get<std::string>();
  if (chosen.empty())
    return Status(ErrorCode::kInvalidArgument,
                  "the model's provenance names no sex: give it (female or male)");
  const Eigen::Index m = static_cast<Eigen::Index>(model.measurementCount());
  std::vector<SizingMeasurement> list;
  const auto& definitions = model.definitions().measurements;
  for (std::size_t i = 0; i < definitions.size(); ++i) {
    const MeasurementDefinition& d = definitions[i];
    SizingMeasurement s;
    s.name = d.name;
    s.unit = d.kind == MeasurementKind::kVolume ? "kg" : "mm";
    s.description = d.description;
    const PlausibleRange range = model.plausibleRange(i);
    s.min = range.min;
    s.max = range.max;
    s.entrySd = entrySd(d);
    for (const char* name : kAskable) s.askable = s.askable || d.name == name;
    list.push_back(std::move(s));
  }
  nlohmann::json source = {{"from", "bodyfit mesh model"},
                           {"components", model.components()},
                           {"training_bodies", model.trainingBodies()}};
  if (provenance.is_object() && provenance.contains("sources"))
    source["sources"] = provenance["sources"];
  const Eigen::VectorXd mean = model.jointMean().tail(m).unaryExpr(&round6);
  const Eigen::MatrixXd cov = model.jointCovariance().bottomRightCorner(m, m).unaryExpr(&round6);
  return SizingModel::fromParts(chosen, std::move(list), mean, cov, source.dump());
}

}  // namespace bodyfit
