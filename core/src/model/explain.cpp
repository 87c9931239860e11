// Model and body facts for user interfaces (bodyfit/explain.h).
#include "bodyfit/explain.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace bodyfit {

std::vector<MeasurementInfo> describeMeasurements(const ShapeModel& model) {
  const auto k = static_cast<Eigen::Index>(model.components());
  const Eigen::VectorXd& mean = model.jointMean();
  const Eigen::MatrixXd& covariance = model.jointCovariance();
  std::vector<MeasurementInfo> out;
  const auto& definitions = model.definitions().measurements;
  for (std::size_t i = 0; i < definitions.size(); ++i) {
    const MeasurementDefinition& d = definitions[i];
    const Eigen::Index j = k + static_cast<Eigen::Index>(i);
    MeasurementInfo info;
    info.name = d.name;
    info.kind = d.kind;
    info.description = d.description;
    info.unit = d.kind == MeasurementKind::kVolume ? "kg" : "mm";
    info.allowance = d.allowanceMm;
    info.populationMean = mean[j];
    info.populationSd = std::sqrt(std::max(0.0, covariance(j, j)));
    const PlausibleRange range = model.plausibleRange(i);
    info.min = range.min;
    info.max = range.max;
    out.push_back(std::move(info));
  }
  return out;
}

std::string modelSex(const ShapeModel& model) {
  const auto provenance = nlohmann::json::parse(model.provenanceJson(), nullptr, false);
  if (!provenance.is_object()) return "";
  const auto sex = provenance.find("sex");
  return sex != provenance.end() && sex->is_string() ? sex->get<std::string>() : "";
}

std::vector<float> vertexNormals(const Mesh& mesh) {
  std::vector<Eigen::Vector3d> sum(mesh.vertexCount(), Eigen::Vector3d::Zero());
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    const Eigen::Vector3d pa = mesh.vertex(a);
    // The cross product's length is twice the area: area weighting comes for free.
    const Eigen::Vector3d n = (mesh.vertex(b) - pa).cross(mesh.vertex(c) - pa);
    sum[a] += n;
    sum[b] += n;
    sum[c] += n;
  }
  std::vector<float> out(3 * sum.size());
  for (std::size_t v = 0; v < sum.size(); ++v) {
    const double length = sum[v].norm();
    const Eigen::Vector3d n = length > 0 && std::isfinite(length) ? Eigen::Vector3d(sum[v] / length)
                                                                  : Eigen::Vector3d::UnitY();
    for (int i = 0; i < 3; ++i) out[3 * v + i] = static_cast<float>(n[i]);
  }
  return out;
}

Result<Explainer> Explainer::create(const ShapeModel& model) {
  BODYFIT_ASSIGN_OR_RETURN(Measurer measurer,
                           Measurer::create(model.meanMesh(), model.definitions()));
  return Explainer(std::make_shared<const Measurer>(std::move(measurer)));
}

Explainer Explainer::create(const Measurer& measurer) {
  return Explainer(std::make_shared<const Measurer>(measurer));
}

Result<std::vector<MeasurementResult>> Explainer::explain(const Mesh& body) const {
  return measurer_->measureDetailed(body, false, true);
}

}  // namespace bodyfit
