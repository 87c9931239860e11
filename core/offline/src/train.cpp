// Training the shape model (docs/method.md §2; Wuhrer & Shu, "Estimating 3D Human Shapes from
// Measurements", MVA 24(6) 2013, §4: PCA of the registered bodies, then a linear map from the
// measurements to the PCA weights). The steps and their choices are documented in bodyfit/train.h.
#include "bodyfit/train.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "util/stopwatch.h"

namespace bodyfit {
namespace {

const char* storageName(BasisStorage s) {
  return s == BasisStorage::kPacked ? "packed" : s == BasisStorage::kInt16 ? "int16" : "float32";
}

using Eigen::MatrixXd;
using Eigen::VectorXd;
using ordered_json = nlohmann::ordered_json;

// Quantisation may cost at most this much (mm, max over vertices of every body), else float32.
constexpr double kMaxQuantisationErrorMm = 0.1;

Status invalid(const std::string& what) {
  return Status(ErrorCode::kInvalidArgument, "train: " + what);
}

// Shortest round-trip text of a number ("0.1", not std::to_string's "0.100000").
std::string numberText(double x) { return ordered_json(x).dump(); }

VectorXd positionsOf(const Mesh& mesh) {
  return Eigen::Map<const Eigen::VectorXf>(mesh.positions.data(),
                                           static_cast<Eigen::Index>(mesh.positions.size()))
      .cast<double>();
}

// Per-vertex distances |d_v| of a 3V displacement.
Eigen::ArrayXd vertexDistances(const VectorXd& d) {
  return Eigen::Map<const MatrixXd>(d.data(), 3, d.size() / 3).colwise().norm().transpose();
}

// Ridge regression of W (K × n) on P (M × n), standardised P, unpenalised intercept (train.h):
// returns B = [B_P, b_0], K × (M + 1).
MatrixXd fitRidge(const MatrixXd& w, const MatrixXd& p, double lambda) {
  const Eigen::Index n = w.cols(), m = p.rows();
  const VectorXd meanW = w.rowwise().mean(), meanP = p.rowwise().mean();
  const MatrixXd pc = p.colwise() - meanP;
  VectorXd sd = (pc.rowwise().squaredNorm() / static_cast<double>(n - 1)).cwiseSqrt();
  for (Eigen::Index j = 0; j < m; ++j)
    if (!(sd[j] > 1e-12)) sd[j] = 1;  // a constant measurement: its z is 0 and its weight too
  const MatrixXd z = sd.cwiseInverse().asDiagonal() * pc;
  const MatrixXd szz = z * z.transpose() / static_cast<double>(n - 1);
  const MatrixXd swz = (w.colwise() - meanW) * z.transpose() / static_cast<double>(n - 1);
  MatrixXd lhs = szz;
  lhs.diagonal().array() += lambda + kRidgeJitter;
  const MatrixXd c = lhs.ldlt().solve(swz.transpose()).transpose();  // K × M
  MatrixXd b(w.rows(), m + 1);
  b.leftCols(m) = c * sd.cwiseInverse().asDiagonal();
  b.col(m) = meanW - b.leftCols(m) * meanP;
  return b;
}

// Deterministic on every platform (std::shuffle's algorithm is not specified): Fisher–Yates with
// mt19937_64, whose output sequence is.
std::vector<int> shuffled(int n, uint64_t seed) {
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(seed);
  for (int i = n - 1; i > 0; --i) std::swap(order[i], order[rng() % static_cast<uint64_t>(i + 1)]);
  return order;
}

// Reconstruction error per K = 1..k of the given bodies with the stored basis: xc.col(b) + shift
// is body b centred on the stored mean (the shift saves a second copy of the training bodies).
std::vector<ReconstructionErrorRow> reconstructionErrors(const MatrixXd& basis, const MatrixXd& xc,
                                                         const VectorXd& shift,
                                                         const std::vector<double>& explained) {
  const Eigen::Index k = basis.cols();
  std::vector<ReconstructionErrorRow> rows(static_cast<std::size_t>(k));
  std::vector<double> sums(static_cast<std::size_t>(k), 0.0);
  double cumulative = 0;
  for (Eigen::Index c = 0; c < k; ++c) {
    cumulative += explained[static_cast<std::size_t>(c)];
    rows[static_cast<std::size_t>(c)].components = static_cast<int>(c + 1);
    rows[static_cast<std::size_t>(c)].cumulativeExplainedVariance = cumulative;
  }
  for (Eigen::Index b = 0; b < xc.cols(); ++b) {
    VectorXd r = xc.col(b) + shift;
    const VectorXd w = basis.transpose() * r;
    for (Eigen::Index c = 0; c < k; ++c) {
      r -= w[c] * basis.col(c);
      const Eigen::ArrayXd d = vertexDistances(r);
      sums[static_cast<std::size_t>(c)] += d.sum();
      auto& row = rows[static_cast<std::size_t>(c)];
      row.maxMm = std::max(row.maxMm, d.maxCoeff());
    }
  }
  const double count = static_cast<double>(xc.cols()) * static_cast<double>(xc.rows() / 3);
  for (Eigen::Index c = 0; c < k; ++c)
    rows[static_cast<std::size_t>(c)].meanMm =
        count > 0 ? sums[static_cast<std::size_t>(c)] / count : 0;
  return rows;
}

ordered_json errorRowsJson(const std::vector<ReconstructionErrorRow>& rows) {
  ordered_json out = ordered_json::array();
  for (const auto& r : rows)
    out.push_back({{"components", r.components},
                   {"cumulative_explained_variance", r.cumulativeExplainedVariance},
                   {"mean_mm", r.meanMm},
                   {"max_mm", r.maxMm}});
  return out;
}

ordered_json regressionJson(const RegressionError& e) {
  return {{"measurements", e.measurements},
          {"mean_mm", e.meanMm},
          {"max_mm", e.maxMm},
          {"worst_body_mean_mm", e.worstBodyMeanMm}};
}

// ---------------------------------------------------------------- trainShapeModel, step by step

std::string idOf(const TrainOptions& options, std::size_t i) {
  return options.bodyIds.empty() ? std::to_string(i) : options.bodyIds[i];
}

std::string bodyName(const TrainOptions& options, std::size_t i) {
  return "body " + std::to_string(i) +
         (options.bodyIds.empty() ? "" : " (" + idOf(options, i) + ")");
}

Status checkOptions(const TrainOptions& options, std::size_t bodies) {
  if (!(options.testFraction >= 0 && options.testFraction < 1))
    return invalid("test fraction must be in [0, 1)");
  if (options.maxComponents < 1 || options.components < 0)
    return invalid("components must be positive");
  if (options.cvFolds < 2) return invalid("cross-validation needs at least 2 folds");
  if (options.ridgeGrid.empty()) return invalid("the ridge grid is empty");
  for (double l : options.ridgeGrid)
    if (!(std::isfinite(l) && l >= 0)) return invalid("ridge grid values must be finite and ≥ 0");
  if (!(std::isfinite(options.densityKgPerM3) && options.densityKgPerM3 >= 0))
    return invalid("density must be finite and ≥ 0");
  if (!options.bodyIds.empty() && options.bodyIds.size() != bodies)
    return invalid("bodyIds has " + std::to_string(options.bodyIds.size()) + " names for " +
                   std::to_string(bodies) + " bodies");
  return Status::ok();
}

// Every body with the template's topology and finite coordinates.
Status checkBodies(const std::vector<Mesh>& bodies, const Mesh& templateMesh,
                   const TrainOptions& options) {
  if (Status s = validateMeshData(templateMesh); !s.isOk())
    return invalid("template: " + s.message());
  const std::size_t v = templateMesh.vertexCount();
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const Mesh& b = bodies[i];
    if (b.vertexCount() != v || b.positions.size() != 3 * v || b.indices != templateMesh.indices)
      return invalid(bodyName(options, i) + " does not have the template's topology (" +
                     std::to_string(b.vertexCount()) + " vertices, " +
                     std::to_string(b.triangleCount()) + " triangles; the template has " +
                     std::to_string(v) + " and " + std::to_string(templateMesh.triangleCount()) +
                     " in the template's order)");
    for (std::size_t c = 0; c < b.positions.size(); ++c)
      if (!std::isfinite(b.positions[c]))
        return invalid(bodyName(options, i) + " has a non-finite coordinate at vertex " +
                       std::to_string(c / 3));
  }
  return Status::ok();
}

// What the steps hand on to each other.
struct Training {
  Training(const std::vector<Mesh>& b, const Mesh& tmpl, const TrainOptions& o)
      : bodies(b), templateMesh(tmpl), options(o), v(tmpl.vertexCount()) {}

  const std::vector<Mesh>& bodies;
  const Mesh& templateMesh;
  const TrainOptions& options;
  std::size_t v = 0;  // vertices
  TrainingReport report;
  // measurements
  MeasurementSet defs;
  double density = 0;
  std::unique_ptr<Measurer> measurer;
  Eigen::Index m = 0;
  MatrixXd measured;  // M × N, input order
  // held-out split
  int total = 0, nTest = 0, kMax = 0;
  std::vector<int> test, train;
  Eigen::Index n = 0;
  // PCA
  MatrixXd xc;  // centred training bodies, 3V × n
  VectorXd mu;
  MatrixXd basis;
  VectorXd lambdas;
  double totalVariance = 0;
  // the stored basis and K
  MatrixXd testXc;   // held-out bodies centred on the stored mean
  VectorXd muShift;  // training bodies centred on the stored mean: xc + shift
  int k = 0;
  BasisStorage storage = BasisStorage::kInt16;
  // regression
  MatrixXd w, pTrain, pTest;
  VectorXd jointMean;
  MatrixXd jointCov, regression;
  double lambda = 0;
  int folds = 0;
};

// The measurements of every body, with the caller's density on the volume definitions.
Status measureBodies(const MeasurementSet& set, Training& t) {
  const TrainOptions& options = t.options;
  t.defs = set;
  t.density = options.densityKgPerM3;
  for (MeasurementDefinition& d : t.defs.measurements)
    if (d.kind == MeasurementKind::kVolume) {
      if (options.densityKgPerM3 > 0) d.densityKgPerM3 = options.densityKgPerM3;
      if (t.density == 0) t.density = d.densityKgPerM3;
    }
  if (t.density == 0) t.density = MeasurementDefinition().densityKgPerM3;  // no body_mass measured
  auto measurer = Measurer::create(t.templateMesh, t.defs);
  if (!measurer.isOk())
    return Status(measurer.status().code(), "train: definitions: " + measurer.status().message());
  t.measurer = std::make_unique<Measurer>(std::move(measurer).value());
  t.m = static_cast<Eigen::Index>(t.defs.measurements.size());
  if (t.m < 1) return invalid("no measurement definitions");
  t.measured.resize(t.m, static_cast<Eigen::Index>(t.bodies.size()));
  for (std::size_t i = 0; i < t.bodies.size(); ++i) {
    auto values = t.measurer->measure(t.bodies[i]);
    if (!values.isOk())
      return Status(values.status().code(),
                    "train: measuring " + bodyName(options, i) + ": " + values.status().message());
    for (Eigen::Index j = 0; j < t.m; ++j) {
      const double x = values.value()[static_cast<std::size_t>(j)];
      if (!std::isfinite(x))
        return invalid("measuring " + bodyName(options, i) + " gave a non-finite " +
                       t.defs.measurements[static_cast<std::size_t>(j)].name);
      t.measured(j, static_cast<Eigen::Index>(i)) = x;
    }
  }
  return Status::ok();
}

// The held-out split: the first round(f·N) of a seeded shuffle, both parts in input order; Kmax
// clamped to what the training bodies allow.
Status splitHeldOut(Training& t) {
  const TrainOptions& options = t.options;
  t.total = static_cast<int>(t.bodies.size());
  t.nTest = static_cast<int>(std::llround(options.testFraction * t.total));
  if (options.testFraction > 0 && t.nTest == 0 && t.total > 0) t.nTest = 1;
  const std::vector<int> order = shuffled(t.total, options.seed);
  t.test.assign(order.begin(), order.begin() + t.nTest);
  t.train.assign(order.begin() + t.nTest, order.end());
  std::sort(t.test.begin(), t.test.end());
  std::sort(t.train.begin(), t.train.end());
  t.n = static_cast<Eigen::Index>(t.train.size());
  t.kMax = options.components > 0 ? options.components : options.maxComponents;
  if (t.n < t.kMax + 2) {
    if (options.components > 0 || t.n < 3)
      return invalid(std::to_string(t.n) + " training bodies (of " + std::to_string(t.total) +
                     ", " + std::to_string(t.nTest) + " held out) are too few: K = " +
                     std::to_string(std::max(t.kMax, 1)) + " components need N ≥ K + 2");
    t.kMax = static_cast<int>(t.n) - 2;
  }
  t.report.trainingBodies = static_cast<int>(t.n);
  t.report.testBodies = t.nTest;
  return Status::ok();
}

// PCA through the n×n Gram matrix; Kmax clamped to the rank.
Status principalComponents(Training& t) {
  const Eigen::Index n = t.n, rows = static_cast<Eigen::Index>(3 * t.v);
  t.xc.resize(rows, n);  // centred in place to hold one 3V×n matrix
  for (Eigen::Index j = 0; j < n; ++j)
    t.xc.col(j) = positionsOf(t.bodies[static_cast<std::size_t>(t.train[j])]);
  t.mu = t.xc.rowwise().mean();
  t.xc.colwise() -= t.mu;
  MatrixXd gram = MatrixXd::Zero(n, n);
  gram.selfadjointView<Eigen::Lower>().rankUpdate(t.xc.transpose());
  gram = gram.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eigen(gram);
  if (eigen.info() != Eigen::Success)
    return Status(ErrorCode::kOptimizationFailed, "train: PCA eigensolver failed");
  t.totalVariance = gram.trace();
  if (!(t.totalVariance > 0)) return invalid("the training bodies are all identical");
  // Only directions with real variance: the centred data have rank ≤ n − 1.
  int rank = 0;
  const double top = eigen.eigenvalues()[n - 1];
  while (rank < n && eigen.eigenvalues()[n - 1 - rank] > 1e-10 * top) ++rank;
  if (rank < t.kMax) {
    if (t.options.components > 0)
      return invalid("the training bodies span only " + std::to_string(rank) +
                     " dimensions, fewer than K = " + std::to_string(t.kMax));
    t.kMax = rank;
  }
  const int kMax = t.kMax;
  t.basis.resize(rows, kMax);
  t.lambdas.resize(kMax);
  for (int c = 0; c < kMax; ++c) {
    t.lambdas[c] = eigen.eigenvalues()[n - 1 - c];
    t.basis.col(c) = t.xc * eigen.eigenvectors().col(n - 1 - c) / std::sqrt(t.lambdas[c]);
  }
  // One modified Gram–Schmidt pass removes the round-off of small components; then a fixed sign.
  for (int c = 0; c < kMax; ++c) {
    for (int j = 0; j < c; ++j)
      t.basis.col(c) -= t.basis.col(j).dot(t.basis.col(c)) * t.basis.col(j);
    t.basis.col(c).normalize();
    Eigen::Index at = 0;
    t.basis.col(c).cwiseAbs().maxCoeff(&at);
    if (t.basis(at, c) < 0) t.basis.col(c) = -t.basis.col(c);
  }
  t.report.maxComponents = kMax;
  for (int c = 0; c < kMax; ++c)
    t.report.explainedVariance.push_back(t.lambdas[c] / t.totalVariance);
  return Status::ok();
}

// The PCA part of the model with K components, its basis as `storage` stores it; the Gaussian and
// the regression left zero.
Result<ShapeModel> storedModel(const Training& t, BasisStorage storage, Eigen::Index k) {
  const Eigen::Index m = t.m;
  ShapeModel::Parts p;
  p.vertexCount = static_cast<uint32_t>(t.v);
  p.faces = t.templateMesh.indices;
  p.definitions = t.defs;
  p.mean = t.mu;
  p.basis = t.basis.leftCols(k);
  p.basisStorage = storage;
  p.variances = t.lambdas.head(k) / static_cast<double>(t.n - 1);
  p.explainedVariance = t.lambdas.head(k) / t.totalVariance;
  p.jointMean = VectorXd::Zero(k + m);
  p.jointCovariance = MatrixXd::Zero(k + m, k + m);
  p.regression = MatrixXd::Zero(k, m + 1);
  p.densityKgPerM3 = t.density;
  p.trainingBodies = static_cast<uint32_t>(t.n);
  return ShapeModel::fromParts(std::move(p));
}

// K by the rule train.h describes, in words in the report.
int chooseComponents(Training& t) {
  const TrainOptions& options = t.options;
  TrainingReport& report = t.report;
  int k = t.kMax;
  if (options.components > 0) {
    report.componentRule = "fixed by the caller";
  } else if (t.nTest == 0) {
    report.componentRule = "no held-out bodies: K = Kmax";
  } else if (options.kTargetMeanMm > 0) {
    report.componentRule = "smallest K with held-out mean reconstruction error ≤ " +
                           numberText(options.kTargetMeanMm) + " mm (else Kmax)";
    for (const auto& r : report.heldOutReconstruction)
      if (r.meanMm <= options.kTargetMeanMm) {
        k = r.components;
        break;
      }
  } else {
    const double limit = report.heldOutReconstruction.back().meanMm + options.kToleranceMm;
    report.componentRule = "smallest K with held-out mean reconstruction error within " +
                           numberText(options.kToleranceMm) +
                           " mm of the error at Kmax = " + std::to_string(t.kMax);
    for (const auto& r : report.heldOutReconstruction)
      if (r.meanMm <= limit) {
        k = r.components;
        break;
      }
  }
  return k;
}

// Quantisation effect at K over every body: the stored basis against the exact one (max vertex
// distance, mm).
double quantisationError(const Training& t, const MatrixXd& basisStored) {
  const MatrixXd exact = t.basis.leftCols(t.k), quant = basisStored.leftCols(t.k);
  double worst = 0;
  auto check = [&](const VectorXd& centredOnStored, const VectorXd& centredOnExact) {
    const VectorXd d = quant * (quant.transpose() * centredOnStored) -
                       exact * (exact.transpose() * centredOnExact) - t.muShift;
    worst = std::max(worst, vertexDistances(d).maxCoeff());
  };
  for (Eigen::Index j = 0; j < t.n; ++j) check(t.xc.col(j) + t.muShift, t.xc.col(j));
  for (int j = 0; j < t.nTest; ++j) check(t.testXc.col(j), t.testXc.col(j) - t.muShift);
  return worst;
}

// The basis as it will be stored, the reconstruction errors per K, the choice of K and the
// storage (int16 unless it costs too much). Returns the PCA model at K.
Result<ShapeModel> selectComponents(Training& t) {
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel provisional, storedModel(t, t.options.basisStorage, t.kMax));
  const VectorXd muStored = provisional.mean();
  const MatrixXd& basisStored = provisional.basis();
  const Eigen::Index rows = static_cast<Eigen::Index>(3 * t.v);
  t.testXc.resize(rows, t.nTest);
  for (int j = 0; j < t.nTest; ++j)
    t.testXc.col(j) =
        positionsOf(t.bodies[static_cast<std::size_t>(t.test[static_cast<std::size_t>(j)])]) -
        muStored;
  t.muShift = t.mu - muStored;
  TrainingReport& report = t.report;
  if (t.nTest > 0)
    report.heldOutReconstruction =
        reconstructionErrors(basisStored, t.testXc, VectorXd::Zero(rows), report.explainedVariance);
  report.trainingReconstruction =
      reconstructionErrors(basisStored, t.xc, t.muShift, report.explainedVariance);
  t.k = chooseComponents(t);
  report.components = t.k;
  t.storage = t.options.basisStorage;
  if (t.storage != BasisStorage::kFloat32) {
    report.quantisationMaxErrorMm = quantisationError(t, basisStored);
    if (report.quantisationMaxErrorMm > kMaxQuantisationErrorMm) t.storage = BasisStorage::kFloat32;
  }
  report.quantised = t.storage != BasisStorage::kFloat32;
  report.basisStorage = t.storage;
  return storedModel(t, t.storage, t.k);
}

// The weights of the training bodies and the joint Gaussian of (W, P).
void jointGaussian(const MatrixXd& a, Training& t) {
  const Eigen::Index k = t.k, m = t.m, n = t.n;
  t.w = a.transpose() * t.xc;
  t.w.colwise() += a.transpose() * t.muShift;
  t.pTrain.resize(m, n);
  t.pTest.resize(m, t.nTest);
  for (Eigen::Index j = 0; j < n; ++j)
    t.pTrain.col(j) = t.measured.col(t.train[static_cast<std::size_t>(j)]);
  for (int j = 0; j < t.nTest; ++j)
    t.pTest.col(j) = t.measured.col(t.test[static_cast<std::size_t>(j)]);
  MatrixXd z(k + m, n);
  z.topRows(k) = t.w;
  z.bottomRows(m) = t.pTrain;
  t.jointMean = z.rowwise().mean();
  const MatrixXd zc = z.colwise() - t.jointMean;
  t.jointCov = zc * zc.transpose() / static_cast<double>(n - 1);
}

// Ridge regression W = B·[P; 1], λ by k-fold cross-validation over the grid.
void ridgeRegression(Training& t) {
  const TrainOptions& options = t.options;
  const Eigen::Index m = t.m, n = t.n;
  t.folds = static_cast<int>(std::min<Eigen::Index>(options.cvFolds, n));
  const std::vector<int> foldOrder = shuffled(static_cast<int>(n), options.seed + 1);
  std::vector<int> foldOf(static_cast<std::size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j)
    foldOf[static_cast<std::size_t>(foldOrder[j])] = static_cast<int>(j % t.folds);
  t.report.cvFolds = t.folds;
  double bestError = 0;
  double lambda = options.ridgeGrid.front();
  for (double l : options.ridgeGrid) {
    double sq = 0;
    for (int f = 0; f < t.folds; ++f) {
      std::vector<Eigen::Index> in, out;
      for (Eigen::Index j = 0; j < n; ++j)
        (foldOf[static_cast<std::size_t>(j)] == f ? out : in).push_back(j);
      if (in.size() < 3 || out.empty()) continue;
      const MatrixXd b = fitRidge(t.w(Eigen::all, in), t.pTrain(Eigen::all, in), l);
      const MatrixXd pred = (b.leftCols(m) * t.pTrain(Eigen::all, out)).colwise() + b.col(m);
      sq += (pred - t.w(Eigen::all, out)).squaredNorm();
    }
    const double rms = std::sqrt(sq / (static_cast<double>(n) * static_cast<double>(t.v)));
    t.report.ridgeCv.push_back({l, rms});
    if (t.report.ridgeCv.size() == 1 || rms < bestError) bestError = rms, lambda = l;
  }
  t.lambda = lambda;
  t.report.ridgeLambda = lambda;
  t.regression = fitRidge(t.w, t.pTrain, lambda);
}

// What the provenance records of the training.
ordered_json trainingInfo(const Training& t) {
  const TrainOptions& options = t.options;
  const TrainingReport& report = t.report;
  ordered_json grid = options.ridgeGrid;
  return {
      {"method",
       "PCA via the Gram matrix of the centred training bodies; W = B·[P; 1], ridge on "
       "standardised measurements, lambda by k-fold cross-validation"},
      {"seed", options.seed},
      {"test_fraction", options.testFraction},
      {"input_bodies", t.total},
      {"training_bodies", t.n},
      {"test_bodies", t.nTest},
      {"max_components", t.kMax},
      {"components", t.k},
      {"component_rule", report.componentRule},
      {"ridge_grid", grid},
      {"ridge_lambda", t.lambda},
      {"cv_folds", t.folds},
      {"basis_storage", storageName(report.basisStorage)},
      {"quantisation_max_error_mm", report.quantisationMaxErrorMm},
      {"held_out_reconstruction_mean_mm",
       t.nTest ? report.heldOutReconstruction[static_cast<std::size_t>(t.k - 1)].meanMm : 0.0},
  };
}

// The model's parts at K, the provenance still empty.
ShapeModel::Parts modelParts(Training& t) {
  const Eigen::Index k = t.k;
  ShapeModel::Parts parts;
  parts.vertexCount = static_cast<uint32_t>(t.v);
  parts.faces = t.templateMesh.indices;
  parts.definitions = std::move(t.defs);
  parts.mean = t.mu;
  parts.basis = t.basis.leftCols(k);
  parts.basisStorage = t.storage;
  parts.variances = t.lambdas.head(k) / static_cast<double>(t.n - 1);
  parts.explainedVariance = t.lambdas.head(k) / t.totalVariance;
  parts.jointMean = t.jointMean;
  parts.jointCovariance = t.jointCov;
  parts.regression = t.regression;
  parts.ridgeLambda = t.lambda;
  parts.densityKgPerM3 = t.density;
  parts.trainingBodies = static_cast<uint32_t>(t.n);
  for (int i : t.test) {
    parts.testIndices.push_back(static_cast<uint32_t>(i));
    parts.testIds.push_back(idOf(t.options, static_cast<std::size_t>(i)));
  }
  parts.provenanceJson = "{}";
  return parts;
}

// Held-out regression error of `subset` given: by B (`full`, all measurements) or by the
// conditional Gaussian.
RegressionError heldOutError(const Training& t, const ShapeModel& model,
                             const std::vector<int>& subset, bool full) {
  RegressionError e;
  for (int s : subset)
    e.measurements.push_back(model.definitions().measurements[static_cast<std::size_t>(s)].name);
  double sum = 0;
  for (int j = 0; j < t.nTest; ++j) {
    VectorXd given(static_cast<Eigen::Index>(subset.size()));
    for (std::size_t s = 0; s < subset.size(); ++s)
      given[static_cast<Eigen::Index>(s)] = t.pTest(subset[s], j);
    const VectorXd wHat = full ? model.regress(t.pTest.col(j))
                               : conditionOnMeasurements(model, subset, given).weights;
    const Eigen::ArrayXd d =
        vertexDistances(model.basis() * wHat - t.testXc.col(j));  // both relative to the stored μ
    sum += d.mean();
    e.maxMm = std::max(e.maxMm, d.maxCoeff());
    e.worstBodyMeanMm = std::max(e.worstBodyMeanMm, d.mean());
  }
  e.meanMm = t.nTest ? sum / t.nTest : 0;
  return e;
}

// The caller's evaluation subsets as measurement indices.
Result<std::vector<std::vector<int>>> evaluationSubsets(const Training& t) {
  std::vector<std::vector<int>> subsets;
  for (const auto& names : t.options.evaluationSubsets) {
    std::vector<int> idx;
    for (const std::string& name : names) {
      const int i = t.measurer->indexOf(name);
      if (i < 0) return invalid("evaluation subset names an unknown measurement '" + name + "'");
      idx.push_back(i);
    }
    subsets.push_back(idx);
  }
  return subsets;
}

// Held-out regression error: all measurements (B), and the caller's subsets (conditional).
void evaluateHeldOut(const Training& t, const ShapeModel& evaluated,
                     const std::vector<std::vector<int>>& subsets, TrainingReport& report) {
  std::vector<int> all(static_cast<std::size_t>(t.m));
  std::iota(all.begin(), all.end(), 0);
  report.heldOutRegression = heldOutError(t, evaluated, all, true);
  for (const auto& idx : subsets)
    report.heldOutSubsets.push_back(heldOutError(t, evaluated, idx, false));
}

}  // namespace

std::string TrainingReport::toJson() const {
  ordered_json j;
  j["input_bodies"] = inputBodies;
  j["training_bodies"] = trainingBodies;
  j["test_bodies"] = testBodies;
  j["max_components"] = maxComponents;
  j["components"] = components;
  j["component_rule"] = componentRule;
  j["explained_variance"] = explainedVariance;
  j["held_out_reconstruction"] = errorRowsJson(heldOutReconstruction);
  j["training_reconstruction"] = errorRowsJson(trainingReconstruction);
  ordered_json cv = ordered_json::array();
  for (const RidgeCvRow& r : ridgeCv)
    cv.push_back({{"lambda", r.lambda}, {"cv_rms_vertex_mm", r.rmsVertexMm}});
  j["ridge_cv"] = {{"folds", cvFolds}, {"rows", cv}, {"chosen_lambda", ridgeLambda}};
  j["held_out_regression"] = regressionJson(heldOutRegression);
  ordered_json subsets = ordered_json::array();
  for (const RegressionError& e : heldOutSubsets) subsets.push_back(regressionJson(e));
  j["held_out_subsets"] = subsets;
  j["basis"] = {{"storage", storageName(basisStorage)},
                {"quantisation_max_error_mm", quantisationMaxErrorMm}};
  j["seconds"] = {{"measure", secondsMeasure},
                  {"pca", secondsPca},
                  {"select_k", secondsSelect},
                  {"regression", secondsRegression}};
  return j.dump(2);
}

Result<TrainedModel> trainShapeModel(const std::vector<Mesh>& bodies, const Mesh& templateMesh,
                                     const MeasurementSet& set, const TrainOptions& options) {
  BODYFIT_RETURN_IF_ERROR(checkOptions(options, bodies.size()));
  ordered_json provenance = ordered_json::parse(options.provenanceJson, nullptr, false);
  if (provenance.is_discarded() || !provenance.is_object())
    return invalid("provenance must be a JSON object");
  BODYFIT_RETURN_IF_ERROR(checkBodies(bodies, templateMesh, options));
  Training t(bodies, templateMesh, options);
  t.report.inputBodies = static_cast<int>(bodies.size());

  Stopwatch watch;
  BODYFIT_RETURN_IF_ERROR(measureBodies(set, t));
  t.report.secondsMeasure = watch.seconds();
  BODYFIT_RETURN_IF_ERROR(splitHeldOut(t));
  watch.restart();
  BODYFIT_RETURN_IF_ERROR(principalComponents(t));
  t.report.secondsPca = watch.seconds();
  watch.restart();
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel atK, selectComponents(t));
  t.report.secondsSelect = watch.seconds();
  watch.restart();
  jointGaussian(atK.basis(), t);
  ridgeRegression(t);

  ordered_json info = trainingInfo(t);
  BODYFIT_ASSIGN_OR_RETURN(auto subsets, evaluationSubsets(t));
  ShapeModel::Parts parts = modelParts(t);
  // The evaluation needs a model with the final arrays; the provenance records its headline.
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel evaluated, ShapeModel::fromParts(parts));
  evaluateHeldOut(t, evaluated, subsets, t.report);
  t.report.secondsRegression = watch.seconds();
  info["held_out_regression_mean_mm"] = t.report.heldOutRegression.meanMm;
  provenance["training"] = info;
  parts.provenanceJson = provenance.dump(-1, ' ', false, ordered_json::error_handler_t::replace);
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel model, ShapeModel::fromParts(std::move(parts)));
  return TrainedModel{std::move(model), std::move(t.report)};
}

}  // namespace bodyfit
