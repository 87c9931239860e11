// Training the shape model (METHOD.md §2; Wuhrer & Shu, "Estimating 3D Human Shapes from
// Measurements", MVA 24(6) 2013, §4: PCA of the registered bodies, then a linear map from the
// measurements to the PCA weights). The steps and their choices are documented in bodyfit/train.h.
#include "bodyfit/train.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

namespace bodyfit {
namespace {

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

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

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
  j["basis"] = {{"storage", quantised ? "int16" : "float32"},
                {"quantisation_max_error_mm", quantisationMaxErrorMm}};
  j["seconds"] = {{"measure", secondsMeasure},
                  {"pca", secondsPca},
                  {"select_k", secondsSelect},
                  {"regression", secondsRegression}};
  return j.dump(2);
}

Result<TrainedModel> trainShapeModel(const std::vector<Mesh>& bodies, const Mesh& templateMesh,
                                     const MeasurementSet& set, const TrainOptions& options) {
  using Clock = std::chrono::steady_clock;
  // --- options and inputs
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
  if (!options.bodyIds.empty() && options.bodyIds.size() != bodies.size())
    return invalid("bodyIds has " + std::to_string(options.bodyIds.size()) + " names for " +
                   std::to_string(bodies.size()) + " bodies");
  ordered_json provenance = ordered_json::parse(options.provenanceJson, nullptr, false);
  if (provenance.is_discarded() || !provenance.is_object())
    return invalid("provenance must be a JSON object");
  if (Status s = validateMeshData(templateMesh); !s.isOk())
    return invalid("template: " + s.message());
  const std::size_t v = templateMesh.vertexCount();
  auto idOf = [&](std::size_t i) {
    return options.bodyIds.empty() ? std::to_string(i) : options.bodyIds[i];
  };
  auto bodyName = [&](std::size_t i) {
    return "body " + std::to_string(i) + (options.bodyIds.empty() ? "" : " (" + idOf(i) + ")");
  };
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    const Mesh& b = bodies[i];
    if (b.vertexCount() != v || b.positions.size() != 3 * v || b.indices != templateMesh.indices)
      return invalid(bodyName(i) + " does not have the template's topology (" +
                     std::to_string(b.vertexCount()) + " vertices, " +
                     std::to_string(b.triangleCount()) + " triangles; the template has " +
                     std::to_string(v) + " and " + std::to_string(templateMesh.triangleCount()) +
                     " in the template's order)");
    for (std::size_t c = 0; c < b.positions.size(); ++c)
      if (!std::isfinite(b.positions[c]))
        return invalid(bodyName(i) + " has a non-finite coordinate at vertex " +
                       std::to_string(c / 3));
  }

  TrainingReport report;
  report.inputBodies = static_cast<int>(bodies.size());

  // --- measurements
  auto start = Clock::now();
  MeasurementSet defs = set;
  double density = options.densityKgPerM3;
  for (MeasurementDefinition& d : defs.measurements)
    if (d.kind == MeasurementKind::kVolume) {
      if (options.densityKgPerM3 > 0) d.densityKgPerM3 = options.densityKgPerM3;
      if (density == 0) density = d.densityKgPerM3;
    }
  if (density == 0) density = MeasurementDefinition().densityKgPerM3;  // no body_mass measured
  auto measurer = Measurer::create(templateMesh, defs);
  if (!measurer.isOk())
    return Status(measurer.status().code(), "train: definitions: " + measurer.status().message());
  const Eigen::Index m = static_cast<Eigen::Index>(defs.measurements.size());
  if (m < 1) return invalid("no measurement definitions");
  MatrixXd measured(m, static_cast<Eigen::Index>(bodies.size()));
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    auto values = measurer.value().measure(bodies[i]);
    if (!values.isOk())
      return Status(values.status().code(),
                    "train: measuring " + bodyName(i) + ": " + values.status().message());
    for (Eigen::Index j = 0; j < m; ++j) {
      const double x = values.value()[static_cast<std::size_t>(j)];
      if (!std::isfinite(x))
        return invalid("measuring " + bodyName(i) + " gave a non-finite " +
                       defs.measurements[static_cast<std::size_t>(j)].name);
      measured(j, static_cast<Eigen::Index>(i)) = x;
    }
  }
  report.secondsMeasure = secondsSince(start);

  // --- held-out split: the first round(f·N) of a seeded shuffle, both parts in input order
  const int total = static_cast<int>(bodies.size());
  int nTest = static_cast<int>(std::llround(options.testFraction * total));
  if (options.testFraction > 0 && nTest == 0 && total > 0) nTest = 1;
  const std::vector<int> order = shuffled(total, options.seed);
  std::vector<int> test(order.begin(), order.begin() + nTest),
      train(order.begin() + nTest, order.end());
  std::sort(test.begin(), test.end());
  std::sort(train.begin(), train.end());
  const Eigen::Index n = static_cast<Eigen::Index>(train.size());
  int kMax = options.components > 0 ? options.components : options.maxComponents;
  if (n < kMax + 2) {
    if (options.components > 0 || n < 3)
      return invalid(std::to_string(n) + " training bodies (of " + std::to_string(total) + ", " +
                     std::to_string(nTest) + " held out) are too few: K = " +
                     std::to_string(std::max(kMax, 1)) + " components need N ≥ K + 2");
    kMax = static_cast<int>(n) - 2;
  }
  report.trainingBodies = static_cast<int>(n);
  report.testBodies = nTest;

  // --- PCA through the n×n Gram matrix
  start = Clock::now();
  const Eigen::Index rows = static_cast<Eigen::Index>(3 * v);
  MatrixXd xc(rows, n);  // centred training bodies (centred in place to hold one 3V×n matrix)
  for (Eigen::Index j = 0; j < n; ++j)
    xc.col(j) = positionsOf(bodies[static_cast<std::size_t>(train[j])]);
  const VectorXd mu = xc.rowwise().mean();
  xc.colwise() -= mu;
  MatrixXd gram = MatrixXd::Zero(n, n);
  gram.selfadjointView<Eigen::Lower>().rankUpdate(xc.transpose());
  gram = gram.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eigen(gram);
  if (eigen.info() != Eigen::Success)
    return Status(ErrorCode::kOptimizationFailed, "train: PCA eigensolver failed");
  const double totalVariance = gram.trace();
  if (!(totalVariance > 0)) return invalid("the training bodies are all identical");
  // Only directions with real variance: the centred data have rank ≤ n − 1.
  int rank = 0;
  const double top = eigen.eigenvalues()[n - 1];
  while (rank < n && eigen.eigenvalues()[n - 1 - rank] > 1e-10 * top) ++rank;
  if (rank < kMax) {
    if (options.components > 0)
      return invalid("the training bodies span only " + std::to_string(rank) +
                     " dimensions, fewer than K = " + std::to_string(kMax));
    kMax = rank;
  }
  MatrixXd basis(rows, kMax);
  VectorXd lambdas(kMax);
  for (int c = 0; c < kMax; ++c) {
    lambdas[c] = eigen.eigenvalues()[n - 1 - c];
    basis.col(c) = xc * eigen.eigenvectors().col(n - 1 - c) / std::sqrt(lambdas[c]);
  }
  // One modified Gram–Schmidt pass removes the round-off of small components; then a fixed sign.
  for (int c = 0; c < kMax; ++c) {
    for (int j = 0; j < c; ++j) basis.col(c) -= basis.col(j).dot(basis.col(c)) * basis.col(j);
    basis.col(c).normalize();
    Eigen::Index at = 0;
    basis.col(c).cwiseAbs().maxCoeff(&at);
    if (basis(at, c) < 0) basis.col(c) = -basis.col(c);
  }
  report.maxComponents = kMax;
  for (int c = 0; c < kMax; ++c) report.explainedVariance.push_back(lambdas[c] / totalVariance);
  report.secondsPca = secondsSince(start);

  // --- the basis as it will be stored, and the choice of K
  start = Clock::now();
  auto stored = [&](BasisStorage storage, Eigen::Index k) -> Result<ShapeModel> {
    ShapeModel::Parts p;
    p.vertexCount = static_cast<uint32_t>(v);
    p.faces = templateMesh.indices;
    p.definitions = defs;
    p.mean = mu;
    p.basis = basis.leftCols(k);
    p.basisStorage = storage;
    p.variances = lambdas.head(k) / static_cast<double>(n - 1);
    p.explainedVariance = lambdas.head(k) / totalVariance;
    p.jointMean = VectorXd::Zero(k + m);
    p.jointCovariance = MatrixXd::Zero(k + m, k + m);
    p.regression = MatrixXd::Zero(k, m + 1);
    p.densityKgPerM3 = density;
    p.trainingBodies = static_cast<uint32_t>(n);
    return ShapeModel::fromParts(std::move(p));
  };
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel provisional, stored(options.basisStorage, kMax));
  const VectorXd muStored = provisional.mean();
  const MatrixXd& basisStored = provisional.basis();
  MatrixXd testXc(rows, nTest);
  for (int j = 0; j < nTest; ++j)
    testXc.col(j) =
        positionsOf(bodies[static_cast<std::size_t>(test[static_cast<std::size_t>(j)])]) - muStored;
  const VectorXd muShift = mu - muStored;  // training bodies centred on the stored mean: xc + shift
  if (nTest > 0)
    report.heldOutReconstruction =
        reconstructionErrors(basisStored, testXc, VectorXd::Zero(rows), report.explainedVariance);
  report.trainingReconstruction =
      reconstructionErrors(basisStored, xc, muShift, report.explainedVariance);
  int k = kMax;
  if (options.components > 0) {
    report.componentRule = "fixed by the caller";
  } else if (nTest == 0) {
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
                           " mm of the error at Kmax = " + std::to_string(kMax);
    for (const auto& r : report.heldOutReconstruction)
      if (r.meanMm <= limit) {
        k = r.components;
        break;
      }
  }
  report.components = k;

  // Quantisation effect at K over every body: the stored basis against the exact one.
  BasisStorage storage = options.basisStorage;
  if (storage == BasisStorage::kInt16) {
    const MatrixXd exact = basis.leftCols(k), quant = basisStored.leftCols(k);
    double worst = 0;
    auto check = [&](const VectorXd& centredOnStored, const VectorXd& centredOnExact) {
      const VectorXd d = quant * (quant.transpose() * centredOnStored) -
                         exact * (exact.transpose() * centredOnExact) - muShift;
      worst = std::max(worst, vertexDistances(d).maxCoeff());
    };
    for (Eigen::Index j = 0; j < n; ++j) check(xc.col(j) + muShift, xc.col(j));
    for (int j = 0; j < nTest; ++j) check(testXc.col(j), testXc.col(j) - muShift);
    report.quantisationMaxErrorMm = worst;
    if (worst > kMaxQuantisationErrorMm) storage = BasisStorage::kFloat32;
  }
  report.quantised = storage == BasisStorage::kInt16;
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel atK, stored(storage, k));
  const MatrixXd& a = atK.basis();
  report.secondsSelect = secondsSince(start);

  // --- weights, joint Gaussian of (W, P), ridge regression with CV over λ
  start = Clock::now();
  MatrixXd w = a.transpose() * xc;
  w.colwise() += a.transpose() * muShift;
  MatrixXd pTrain(m, n), pTest(m, nTest);
  for (Eigen::Index j = 0; j < n; ++j)
    pTrain.col(j) = measured.col(train[static_cast<std::size_t>(j)]);
  for (int j = 0; j < nTest; ++j) pTest.col(j) = measured.col(test[static_cast<std::size_t>(j)]);
  MatrixXd z(k + m, n);
  z.topRows(k) = w;
  z.bottomRows(m) = pTrain;
  const VectorXd jointMean = z.rowwise().mean();
  const MatrixXd zc = z.colwise() - jointMean;
  const MatrixXd jointCov = zc * zc.transpose() / static_cast<double>(n - 1);

  const int folds = static_cast<int>(std::min<Eigen::Index>(options.cvFolds, n));
  const std::vector<int> foldOrder = shuffled(static_cast<int>(n), options.seed + 1);
  std::vector<int> foldOf(static_cast<std::size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j)
    foldOf[static_cast<std::size_t>(foldOrder[j])] = static_cast<int>(j % folds);
  report.cvFolds = folds;
  double bestError = 0;
  double lambda = options.ridgeGrid.front();
  for (double l : options.ridgeGrid) {
    double sq = 0;
    for (int f = 0; f < folds; ++f) {
      std::vector<Eigen::Index> in, out;
      for (Eigen::Index j = 0; j < n; ++j)
        (foldOf[static_cast<std::size_t>(j)] == f ? out : in).push_back(j);
      if (in.size() < 3 || out.empty()) continue;
      const MatrixXd b = fitRidge(w(Eigen::all, in), pTrain(Eigen::all, in), l);
      const MatrixXd pred = (b.leftCols(m) * pTrain(Eigen::all, out)).colwise() + b.col(m);
      sq += (pred - w(Eigen::all, out)).squaredNorm();
    }
    const double rms = std::sqrt(sq / (static_cast<double>(n) * static_cast<double>(v)));
    report.ridgeCv.push_back({l, rms});
    if (report.ridgeCv.size() == 1 || rms < bestError) bestError = rms, lambda = l;
  }
  report.ridgeLambda = lambda;
  const MatrixXd regression = fitRidge(w, pTrain, lambda);

  // --- the model
  ordered_json grid = options.ridgeGrid;
  ordered_json trainingInfo = {
      {"method",
       "PCA via the Gram matrix of the centred training bodies; W = B·[P; 1], ridge on "
       "standardised measurements, lambda by k-fold cross-validation"},
      {"seed", options.seed},
      {"test_fraction", options.testFraction},
      {"input_bodies", total},
      {"training_bodies", n},
      {"test_bodies", nTest},
      {"max_components", kMax},
      {"components", k},
      {"component_rule", report.componentRule},
      {"ridge_grid", grid},
      {"ridge_lambda", lambda},
      {"cv_folds", folds},
      {"basis_storage", report.quantised ? "int16" : "float32"},
      {"quantisation_max_error_mm", report.quantisationMaxErrorMm},
      {"held_out_reconstruction_mean_mm",
       nTest ? report.heldOutReconstruction[static_cast<std::size_t>(k - 1)].meanMm : 0.0},
  };
  ShapeModel::Parts parts;
  parts.vertexCount = static_cast<uint32_t>(v);
  parts.faces = templateMesh.indices;
  parts.definitions = std::move(defs);
  parts.mean = mu;
  parts.basis = basis.leftCols(k);
  parts.basisStorage = storage;
  parts.variances = lambdas.head(k) / static_cast<double>(n - 1);
  parts.explainedVariance = lambdas.head(k) / totalVariance;
  parts.jointMean = jointMean;
  parts.jointCovariance = jointCov;
  parts.regression = regression;
  parts.ridgeLambda = lambda;
  parts.densityKgPerM3 = density;
  parts.trainingBodies = static_cast<uint32_t>(n);
  for (int i : test) {
    parts.testIndices.push_back(static_cast<uint32_t>(i));
    parts.testIds.push_back(idOf(static_cast<std::size_t>(i)));
  }

  // --- held-out regression error: all measurements (B), and the caller's subsets (conditional)
  auto evaluate = [&](const ShapeModel& model, const std::vector<int>& subset,
                      bool full) -> RegressionError {
    RegressionError e;
    for (int s : subset)
      e.measurements.push_back(model.definitions().measurements[static_cast<std::size_t>(s)].name);
    double sum = 0;
    for (int j = 0; j < nTest; ++j) {
      VectorXd given(static_cast<Eigen::Index>(subset.size()));
      for (std::size_t s = 0; s < subset.size(); ++s)
        given[static_cast<Eigen::Index>(s)] = pTest(subset[s], j);
      const VectorXd wHat = full ? model.regress(pTest.col(j))
                                 : conditionOnMeasurements(model, subset, given).weights;
      const Eigen::ArrayXd d =
          vertexDistances(model.basis() * wHat - testXc.col(j));  // both relative to the stored μ
      sum += d.mean();
      e.maxMm = std::max(e.maxMm, d.maxCoeff());
      e.worstBodyMeanMm = std::max(e.worstBodyMeanMm, d.mean());
    }
    e.meanMm = nTest ? sum / nTest : 0;
    return e;
  };
  std::vector<int> all(static_cast<std::size_t>(m));
  std::iota(all.begin(), all.end(), 0);
  std::vector<std::vector<int>> subsets;
  for (const auto& names : options.evaluationSubsets) {
    std::vector<int> idx;
    for (const std::string& name : names) {
      const int i = measurer.value().indexOf(name);
      if (i < 0) return invalid("evaluation subset names an unknown measurement '" + name + "'");
      idx.push_back(i);
    }
    subsets.push_back(idx);
  }
  // The evaluation needs a model with the final arrays; the provenance records its headline.
  parts.provenanceJson = "{}";
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel evaluated, ShapeModel::fromParts(parts));
  report.heldOutRegression = evaluate(evaluated, all, true);
  for (const auto& idx : subsets) report.heldOutSubsets.push_back(evaluate(evaluated, idx, false));
  report.secondsRegression = secondsSince(start);
  trainingInfo["held_out_regression_mean_mm"] = report.heldOutRegression.meanMm;
  provenance["training"] = trainingInfo;
  parts.provenanceJson = provenance.dump(-1, ' ', false, ordered_json::error_handler_t::replace);
  BODYFIT_ASSIGN_OR_RETURN(ShapeModel model, ShapeModel::fromParts(std::move(parts)));
  return TrainedModel{std::move(model), std::move(report)};
}

}  // namespace bodyfit
