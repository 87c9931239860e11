// Conditioning the model's joint Gaussian of (PCA weights, measurements) on any subset of the
// measurements (docs/method.md §2, the product's extension of the paper's full-set regression).
#include <algorithm>
#include <cmath>

#include "bodyfit/model.h"

namespace bodyfit {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// The given measurements' rows in the joint (weights, measurements) vector.
std::vector<Eigen::Index> jointIndices(const ShapeModel& model, const std::vector<int>& given) {
  const Eigen::Index k = static_cast<Eigen::Index>(model.components());
  std::vector<Eigen::Index> idx(given.size());
  for (std::size_t a = 0; a < given.size(); ++a) idx[a] = k + given[a];
  return idx;
}

// Σ_SS of the given measurements with the model's ridge, (λ + jitter)·diag(Σ_SS), on its
// diagonal: what conditioning solves with, so the prediction and its expected error share it.
MatrixXd ridgedGivenBlock(const ShapeModel& model, const std::vector<Eigen::Index>& idx) {
  MatrixXd sss = model.jointCovariance()(idx, idx);
  sss.diagonal() += (model.ridgeLambda() + kRidgeJitter) * sss.diagonal();
  return sss;
}

}  // namespace

Conditional conditionOnMeasurements(const ShapeModel& model, const std::vector<int>& given,
                                    const VectorXd& values) {
  const Eigen::Index k = static_cast<Eigen::Index>(model.components());
  const Eigen::Index m = static_cast<Eigen::Index>(model.measurementCount());
  const MatrixXd& cov = model.jointCovariance();
  const VectorXd& mean = model.jointMean();
  const std::vector<Eigen::Index> idx = jointIndices(model, given);
  const MatrixXd sxs = cov(Eigen::all, idx);  // every variable against the given ones
  VectorXd ds(static_cast<Eigen::Index>(idx.size()));
  for (std::size_t a = 0; a < idx.size(); ++a) ds[a] = values[a] - mean[idx[a]];
  const Eigen::LDLT<MatrixXd> solver(ridgedGivenBlock(model, idx));
  const VectorXd shift = sxs * solver.solve(ds);
  Conditional c;
  c.weights = mean.head(k) + shift.head(k);
  c.measurementMean = mean.tail(m) + shift.tail(m);
  const MatrixXd explained = sxs.bottomRows(m) * solver.solve(sxs.bottomRows(m).transpose());
  c.measurementSd.resize(m);
  for (Eigen::Index i = 0; i < m; ++i)
    c.measurementSd[i] = std::sqrt(std::max(0.0, cov(k + i, k + i) - explained(i, i)));
  for (std::size_t a = 0; a < given.size(); ++a) {
    c.measurementMean[given[a]] = values[a];
    c.measurementSd[given[a]] = 0;
  }
  return c;
}

double expectedConditionalVertexRms(const ShapeModel& model, const std::vector<int>& given) {
  const Eigen::Index k = static_cast<Eigen::Index>(model.components());
  const MatrixXd& cov = model.jointCovariance();
  const std::vector<Eigen::Index> idx = jointIndices(model, given);
  // The error of w_hat = μ_W + G (s − μ_S), with conditionOnMeasurements' gain G (its ridge
  // included): E[e eᵀ] = Σ_WW − G Σ_SW − Σ_WS Gᵀ + G Σ_SS Gᵀ.
  const MatrixXd sws = cov(Eigen::seqN(0, k), idx);
  const MatrixXd sss = cov(idx, idx);
  const MatrixXd gain = ridgedGivenBlock(model, idx).ldlt().solve(sws.transpose()).transpose();
  const MatrixXd error = cov.topLeftCorner(k, k) - gain * sws.transpose() - sws * gain.transpose() +
                         gain * sss * gain.transpose();
  // Per vertex, the trace of the 3 × 3 block of A E[e eᵀ] Aᵀ.
  const MatrixXd& a = model.basis();
  const MatrixXd ae = a * error;
  const Eigen::Index vertices = a.rows() / 3;
  double sum = 0;
  for (Eigen::Index v = 0; v < vertices; ++v)
    sum += std::sqrt(
        std::max(0.0, (ae.middleRows(3 * v, 3).cwiseProduct(a.middleRows(3 * v, 3))).sum()));
  return sum / static_cast<double>(vertices);
}

}  // namespace bodyfit
