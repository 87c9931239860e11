// ShapeModel: consistency checks, basis storage (float32 or per-column int16) and the linear maps
// of docs/method.md §2 (reconstruct, project, regress). The file format is in model_file.cpp.
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>

#include "bodyfit/model.h"

namespace bodyfit {
namespace {

using ordered_json = nlohmann::ordered_json;

// int16 levels per sign: symmetric, so −max and +max quantise alike.
constexpr double kQuantLevels = 32767.0;
// The packed mean is int32 steps of kPackedMeanStepMm: far inside that range (a body is ~2 m).
constexpr double kMaxPackedMeanMm = 1e6;

bool allFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

std::string sizeText(Eigen::Index got, Eigen::Index want) {
  return std::to_string(got) + " (expected " + std::to_string(want) + ")";
}

}  // namespace

std::string ShapeModel::inconsistency(const Parts& p) {
  const Eigen::Index v3 = 3 * static_cast<Eigen::Index>(p.vertexCount);
  const Eigen::Index k = p.basis.cols();
  const Eigen::Index m = static_cast<Eigen::Index>(p.definitions.measurements.size());
  if (p.vertexCount < 3) return "fewer than 3 vertices";
  if (p.faces.size() < 3 || p.faces.size() % 3) return "faces must be 3 indices per triangle";
  for (std::size_t i = 0; i < p.faces.size(); ++i)
    if (p.faces[i] >= p.vertexCount)
      return "face index " + std::to_string(p.faces[i]) + " at " + std::to_string(i) +
             " is not below the vertex count " + std::to_string(p.vertexCount);
  if (p.definitions.vertexCount != p.vertexCount)
    return "the measurement definitions are for " + std::to_string(p.definitions.vertexCount) +
           " vertices, the model has " + std::to_string(p.vertexCount);
  if (m < 1) return "no measurement definitions";
  if (p.mean.size() != v3) return "mean has size " + sizeText(p.mean.size(), v3);
  if (!p.mean.allFinite()) return "mean holds a non-finite value";
  if (k < 1) return "no components";
  if (p.basis.rows() != v3) return "basis has " + sizeText(p.basis.rows(), v3) + " rows";
  // One pass for both checks, not two: every model load runs it over the whole basis.
  const double* value = p.basis.data();
  for (Eigen::Index c = 0; c < k; ++c) {
    bool nonZero = false;
    for (Eigen::Index r = 0; r < v3; ++r, ++value) {
      if (!std::isfinite(*value)) return "basis holds a non-finite value";
      nonZero |= *value != 0;
    }
    if (!nonZero) return "basis column " + std::to_string(c) + " is zero";
  }
  if (p.variances.size() != k) return "variances has size " + sizeText(p.variances.size(), k);
  if (!p.variances.allFinite() || (p.variances.array() < 0).any())
    return "variances must be finite and non-negative";
  if (p.explainedVariance.size() != k)
    return "explained variance has size " + sizeText(p.explainedVariance.size(), k);
  if (!p.explainedVariance.allFinite() || (p.explainedVariance.array() < 0).any() ||
      (p.explainedVariance.array() > 1 + 1e-9).any())
    return "explained variance fractions must lie in [0, 1]";
  if (p.jointMean.size() != k + m)
    return "joint mean has size " + sizeText(p.jointMean.size(), k + m);
  if (!p.jointMean.allFinite()) return "joint mean holds a non-finite value";
  if (p.jointCovariance.rows() != k + m || p.jointCovariance.cols() != k + m)
    return "joint covariance is " + std::to_string(p.jointCovariance.rows()) + "×" +
           std::to_string(p.jointCovariance.cols()) + " (expected " + std::to_string(k + m) +
           " square)";
  if (!allFinite(p.jointCovariance) || (p.jointCovariance.diagonal().array() < 0).any())
    return "joint covariance must be finite with a non-negative diagonal";
  if (p.regression.rows() != k || p.regression.cols() != m + 1)
    return "regression is " + std::to_string(p.regression.rows()) + "×" +
           std::to_string(p.regression.cols()) + " (expected " + std::to_string(k) + "×" +
           std::to_string(m + 1) + ")";
  if (!allFinite(p.regression)) return "regression holds a non-finite value";
  if (!(std::isfinite(p.ridgeLambda) && p.ridgeLambda >= 0)) return "ridge λ must be ≥ 0";
  if (!(std::isfinite(p.densityKgPerM3) && p.densityKgPerM3 > 0)) return "density must be positive";
  if (static_cast<Eigen::Index>(p.trainingBodies) < k + 2)
    return "training bodies (" + std::to_string(p.trainingBodies) + ") fewer than K + 2";
  if (p.testIndices.size() != p.testIds.size()) return "test split indices and ids differ in count";
  if (p.rig)
    if (std::string why = rigInconsistency(*p.rig, p.vertexCount); !why.empty()) return why;
  return "";
}

Result<ShapeModel> ShapeModel::withRig(Rig rig) const {
  if (std::string why = rigInconsistency(rig, parts_.vertexCount); !why.empty())
    return Status(ErrorCode::kInvalidArgument, "shape model: " + why);
  ShapeModel model = *this;
  model.parts_.rig = std::move(rig);
  return model;
}

Result<ShapeModel> ShapeModel::fromParts(Parts parts) {
  const auto provenance = ordered_json::parse(parts.provenanceJson, nullptr, false);
  if (provenance.is_discarded() || !provenance.is_object())
    return Status(ErrorCode::kInvalidArgument, "shape model: provenance must be a JSON object");
  parts.provenanceJson = provenance.dump(-1, ' ', false, ordered_json::error_handler_t::replace);
  if (std::string why = inconsistency(parts); !why.empty())
    return Status(ErrorCode::kInvalidArgument, "shape model: " + why);

  if (parts.basisStorage == BasisStorage::kPacked) {
    if (!(std::isfinite(parts.packedStepMm) && parts.packedStepMm > 0))
      return Status(ErrorCode::kInvalidArgument,
                    "shape model: the packed basis step must be a positive number of mm");
    if (parts.mean.cwiseAbs().maxCoeff() >= kMaxPackedMeanMm)
      return Status(ErrorCode::kInvalidArgument,
                    "shape model: a mean coordinate beyond the packed range of ±" +
                        std::to_string(kMaxPackedMeanMm) + " mm");
  }

  ShapeModel model;
  model.parts_ = std::move(parts);
  Parts& p = model.parts_;
  // Hold exactly what the file holds, so a trained model and its loaded file agree to the bit.
  if (p.basisStorage == BasisStorage::kPacked)
    p.mean = (p.mean / kPackedMeanStepMm).array().round() * kPackedMeanStepMm;
  else
    p.mean = p.mean.cast<float>().cast<double>();
  if (p.basisStorage == BasisStorage::kFloat32) {
    p.basis = p.basis.cast<float>().cast<double>();
    return model;
  }
  const Eigen::Index rows = p.basis.rows(), k = p.basis.cols();
  std::vector<int16_t> quantised(static_cast<std::size_t>(rows * k));
  model.basisScale_.resize(static_cast<std::size_t>(k));
  for (Eigen::Index c = 0; c < k; ++c) {
    // int16: the column's own range over 32767 levels. Packed: the step that moves a vertex
    // coordinate by packedStepMm at one SD of the weight (unless the range needs a coarser one).
    const double fullRange = p.basis.col(c).cwiseAbs().maxCoeff() / kQuantLevels;
    double scale = fullRange;
    if (p.basisStorage == BasisStorage::kPacked && p.variances[c] > 0)
      scale = std::max(fullRange, p.packedStepMm / std::sqrt(p.variances[c]));
    model.basisScale_[c] = static_cast<float>(scale);
    // Rounded to float32 first: the stored scale is what dequantises.
    const double stored = static_cast<double>(model.basisScale_[c]);
    for (Eigen::Index r = 0; r < rows; ++r) {
      const double q = std::clamp(std::round(p.basis(r, c) / stored), -kQuantLevels, kQuantLevels);
      quantised[static_cast<std::size_t>(c * rows + r)] = static_cast<int16_t>(q);
    }
  }
  model.dequantiseBasis(reinterpret_cast<const uint8_t*>(quantised.data()));
  return model;
}

Result<ShapeModel> ShapeModel::withBasisStorage(BasisStorage storage, double packedStepMm) const {
  Parts p = parts_;
  p.basisStorage = storage;
  p.packedStepMm = packedStepMm;
  return fromParts(std::move(p));
}

void ShapeModel::dequantiseBasis(const uint8_t* int16Values) {
  const Eigen::Index rows = 3 * static_cast<Eigen::Index>(parts_.vertexCount);
  const Eigen::Index k = static_cast<Eigen::Index>(basisScale_.size());
  parts_.basis.resize(rows, k);
  // Straight from the stored bytes (fromBytes passes the file's), with no int16 copy kept. On a
  // first load in wasm most of this loop's time is first-touch of the 12 MB it writes (measured
  // 35 ms cold against 1 ms warm, even with optimised code).
  const uint8_t* in = int16Values;
  double* out = parts_.basis.data();
  for (Eigen::Index c = 0; c < k; ++c) {
    const double scale = static_cast<double>(basisScale_[c]);
    for (Eigen::Index r = 0; r < rows; ++r, in += sizeof(int16_t)) {
      int16_t q;
      std::memcpy(&q, in, sizeof q);  // one (unaligned) load
      *out++ = static_cast<double>(q) * scale;
    }
  }
}

std::vector<int16_t> ShapeModel::quantisedBasis() const {
  std::vector<int16_t> q(static_cast<std::size_t>(parts_.basis.size()));
  const double* in = parts_.basis.data();
  const Eigen::Index rows = parts_.basis.rows();
  for (std::size_t i = 0; i < q.size(); ++i)
    q[i] = static_cast<int16_t>(
        std::lround(in[i] / static_cast<double>(basisScale_[i / static_cast<std::size_t>(rows)])));
  return q;
}

std::vector<std::string> ShapeModel::measurementNames() const {
  std::vector<std::string> names;
  for (const MeasurementDefinition& d : parts_.definitions.measurements) names.push_back(d.name);
  return names;
}

int ShapeModel::measurementIndex(const std::string& name) const {
  return parts_.definitions.measurementIndex(name);
}

PlausibleRange ShapeModel::plausibleRange(std::size_t index) const {
  const MeasurementDefinition& d = parts_.definitions.measurements[index];
  if (d.plausibleRange) return *d.plausibleRange;
  const auto j = static_cast<Eigen::Index>(components() + index);
  const double mean = parts_.jointMean[j];
  const double sd = std::sqrt(std::max(0.0, parts_.jointCovariance(j, j)));
  return {std::max(0.0, mean - kPlausibleRangeSd * sd), mean + kPlausibleRangeSd * sd};
}

Mesh ShapeModel::meanMesh() const {
  Mesh mesh;
  mesh.positions.resize(static_cast<std::size_t>(parts_.mean.size()));
  for (Eigen::Index i = 0; i < parts_.mean.size(); ++i)
    mesh.positions[static_cast<std::size_t>(i)] = static_cast<float>(parts_.mean[i]);
  mesh.indices = parts_.faces;
  return mesh;
}

Mesh ShapeModel::reconstruct(const Eigen::VectorXd& weights) const {
  assert(weights.size() == static_cast<Eigen::Index>(components()));
  const Eigen::Index k = std::min<Eigen::Index>(weights.size(), parts_.basis.cols());
  // Four columns per pass over x: Eigen's matrix-vector product has no wasm SIMD kernel and ran
  // 1.49 ms against this loop's 0.71 ms in wasm (LLVM vectorises it with -msimd128); natively the
  // two are equal.
  Eigen::VectorXd x = parts_.mean;
  const Eigen::Index n = x.size();
  double* xp = x.data();
  Eigen::Index c = 0;
  for (; c + 3 < k; c += 4) {
    const double* a0 = parts_.basis.col(c).data();
    const double* a1 = parts_.basis.col(c + 1).data();
    const double* a2 = parts_.basis.col(c + 2).data();
    const double* a3 = parts_.basis.col(c + 3).data();
    const double w0 = weights[c], w1 = weights[c + 1], w2 = weights[c + 2], w3 = weights[c + 3];
    for (Eigen::Index i = 0; i < n; ++i) xp[i] += a0[i] * w0 + a1[i] * w1 + a2[i] * w2 + a3[i] * w3;
  }
  for (; c < k; ++c) {
    const double* a = parts_.basis.col(c).data();
    const double w = weights[c];
    for (Eigen::Index i = 0; i < n; ++i) xp[i] += a[i] * w;
  }
  Mesh mesh;
  mesh.positions.resize(static_cast<std::size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.size(); ++i)
    mesh.positions[static_cast<std::size_t>(i)] = static_cast<float>(x[i]);
  mesh.indices = parts_.faces;
  return mesh;
}

Eigen::VectorXd ShapeModel::project(const Mesh& body) const {
  assert(body.positions.size() == static_cast<std::size_t>(parts_.mean.size()));
  if (body.positions.size() != static_cast<std::size_t>(parts_.mean.size()))
    return Eigen::VectorXd::Zero(parts_.basis.cols());
  const Eigen::VectorXd x =
      Eigen::Map<const Eigen::VectorXf>(body.positions.data(), parts_.mean.size()).cast<double>();
  return parts_.basis.transpose() * (x - parts_.mean);
}

Eigen::VectorXd ShapeModel::regress(const Eigen::VectorXd& measurements) const {
  const Eigen::Index m = static_cast<Eigen::Index>(measurementCount());
  assert(measurements.size() == m);
  if (measurements.size() != m) return Eigen::VectorXd::Zero(parts_.basis.cols());
  return parts_.regression.leftCols(m) * measurements + parts_.regression.col(m);
}

}  // namespace bodyfit
