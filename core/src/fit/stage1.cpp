// Stage 1: see stage1.h. The solver's helpers stay out of line ([[gnu::noinline]]): inlined
// into one function they made a 26 KB wasm function, and V8 compiles a function whole.
#include "fit/stage1.h"

#include <algorithm>
#include <cmath>

namespace bodyfit::fit {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// J = G A for stage 1: row j is measurement given[j]'s sparse vertex gradient, over its
// allowance, times the basis, summed over the basis rows it touches. Those rows come from the
// row-major copy: a row of the column-major basis strides by 3V, and summing over them was a
// third of stage 1's time.
MatrixXd weightJacobian(const std::vector<MeasurementResult>& measured,
                        const std::vector<int>& given, const std::vector<double>& allowance,
                        const Estimator::Impl::BasisRows& rows) {
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jac =
      Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(given.size()), rows.cols());
  for (std::size_t j = 0; j < given.size(); ++j) {
    const SparseGradient& g = measured[given[j]].gradient;
    const double s = allowance[given[j]];
    auto row = jac.row(static_cast<Eigen::Index>(j));
    for (std::size_t e = 0; e < g.vertices.size(); ++e) {
      const Eigen::Index base = 3 * static_cast<Eigen::Index>(g.vertices[e]);
      for (int c = 0; c < 3; ++c)
        if (g.d[e][c] != 0) row += (g.d[e][c] / s) * rows.row(base + c).cast<double>();
    }
  }
  return jac;
}

// Stage 1 by Levenberg–Marquardt on the weights: residuals r_j = (m_j(Aw + μ) − t_j) / s_j,
// the prior √γ w_k / σ_k, and (outside the trust region) the wall √c (r² − R²); normal equations
// of size K, damped by ν·diag. A step is kept only if it lowers the energy (re-measured). Stops
// when every |r_j| ≤ 0.05 (a twentieth of the allowance), the energy stops falling, or after
// `iterations`. Returns the iterations taken; `failed` when the first body cannot be measured.
[[gnu::noinline]] int pcaGaussNewton(const Estimator::Impl& impl, const std::vector<int>& given,
                                     const std::vector<double>& targets, const Tuning& tuning,
                                     VectorXd& w, bool& failed) {
  const ShapeModel& model = impl.model;
  const Eigen::Index k = model.basis().cols();
  const VectorXd invVar = model.variances().cwiseInverse();
  const double gamma = tuning.priorWeight, maxR2 = tuning.maxMahalanobis * tuning.maxMahalanobis;
  constexpr double kWall = 100;
  const std::size_t m = given.size();
  // The prior pulls towards `anchor`: the start (the conditional mean: stage 1 then only
  // corrects what the linear prediction missed) or the model's mean.
  const VectorXd anchor = tuning.priorAtStart ? w : VectorXd::Zero(k);
  auto energyOf = [&](const VectorXd& x, const std::vector<MeasurementResult>& values) {
    const double r2 = x.cwiseProduct(x).cwiseProduct(invVar).sum();
    double e = gamma * (x - anchor).cwiseProduct(x - anchor).cwiseProduct(invVar).sum();
    if (maxR2 > 0 && r2 > maxR2) e += kWall * (r2 - maxR2) * (r2 - maxR2);
    for (std::size_t j = 0; j < m; ++j) {
      const double r = (values[given[j]].value - targets[j]) / impl.allowance[given[j]];
      e += r * r;
    }
    return e;
  };
  double nu = 1e-3;
  int taken = 0;
  bool done = false;
  // The current body's measurements with their gradients. A candidate step is measured with
  // gradients too, so an accepted one is the next iteration's linearisation without measuring
  // the same body twice (a gradient pass costs ~1.3× a plain one; a repeat costs 1×).
  auto measured = impl.measurer->measureDetailed(model.reconstruct(w), true, false);
  if (!measured.isOk()) {
    failed = true;
    return 0;
  }
  for (int iteration = 0; iteration < tuning.pcaIterations && !done; ++iteration) {
    const double energy = energyOf(w, measured.value());
    VectorXd res(static_cast<Eigen::Index>(m));
    double worst = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const MeasurementResult& r = measured.value()[given[j]];
      res[static_cast<Eigen::Index>(j)] = (r.value - targets[j]) / impl.allowance[given[j]];
      worst = std::max(worst, std::abs(res[static_cast<Eigen::Index>(j)]));
    }
    if (worst <= 0.05) break;
    const MatrixXd jac = weightJacobian(measured.value(), given, impl.allowance, impl.basisRows());
    MatrixXd h = jac.transpose() * jac;
    VectorXd g = jac.transpose() * res;
    h.diagonal() += gamma * invVar;
    g += gamma * invVar.cwiseProduct(w - anchor);
    const double r2 = w.cwiseProduct(w).cwiseProduct(invVar).sum();
    if (maxR2 > 0 && r2 > maxR2) {  // wall residual √c (r² − R²), gradient 2√c D w
      const VectorXd dw = 2 * std::sqrt(kWall) * invVar.cwiseProduct(w);
      h += dw * dw.transpose();
      g += dw * (std::sqrt(kWall) * (r2 - maxR2));
    }
    bool accepted = false;
    for (int attempt = 0; attempt < 8 && !accepted; ++attempt) {
      MatrixXd damped = h;
      damped.diagonal() += nu * h.diagonal().cwiseMax(1e-12);
      const VectorXd step = damped.ldlt().solve(-g);
      if (!step.allFinite()) {
        nu *= 10;
        continue;
      }
      const VectorXd candidate = w + step;
      auto next = impl.measurer->measureDetailed(model.reconstruct(candidate), true, false);
      const double candidateEnergy = next.isOk() ? energyOf(candidate, next.value()) : energy;
      if (candidateEnergy < energy) {
        w = candidate;
        measured = std::move(next);
        nu = std::max(1e-7, nu / 3);
        accepted = true;
        ++taken;
        done = energy - candidateEnergy < 1e-3 * energy;  // no longer worth a measurement
      } else {
        nu *= 8;
      }
    }
    if (!accepted) break;
  }
  return taken;
}

}  // namespace

VectorXd robustStart(const Estimator::Impl& impl, const Requests& r, const Tuning& tuning,
                     const VectorXd& weights) {
  VectorXd start = weights;
  if (tuning.observationNoise <= 0) return start;
  const ShapeModel& model = impl.model;
  const Eigen::Index k = static_cast<Eigen::Index>(model.components());
  const MatrixXd& cov = model.jointCovariance();
  const VectorXd& mean = model.jointMean();
  std::vector<Eigen::Index> idx;
  for (int g : r.given) idx.push_back(k + g);
  MatrixXd sss = cov(idx, idx);
  VectorXd ds(static_cast<Eigen::Index>(idx.size()));
  for (std::size_t a = 0; a < idx.size(); ++a) {
    const double tau = tuning.observationNoise * impl.allowance[r.given[a]];
    sss(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(a)) += tau * tau;
    ds[static_cast<Eigen::Index>(a)] = r.targets[a] - mean[idx[a]];
  }
  const VectorXd robust = mean.head(k) + cov(Eigen::seqN(0, k), idx) * sss.ldlt().solve(ds);
  if (robust.allFinite()) start = robust;
  const double radius = mahalanobis(model, start);
  if (tuning.maxMahalanobis > 0 && radius > tuning.maxMahalanobis)
    start *= tuning.maxMahalanobis / radius;
  return start;
}

void runStage1(const Estimator::Impl& impl, const Requests& r, const Tuning& tuning,
               const VectorXd& start, VectorXd& weights, Estimate& out) {
  const Clock::time_point t0 = Clock::now();
  VectorXd w = start;
  bool failed = false;
  out.pcaIterations = pcaGaussNewton(impl, r.given, r.targets, tuning, w, failed);
  if (w.allFinite() && !failed) weights = w;
  out.timings.pcaMs = msSince(t0);
}

}  // namespace bodyfit::fit
