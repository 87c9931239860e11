// The ANSUR-matched training population (population.h). Bounded Levenberg–Marquardt: Moré, "The
// Levenberg-Marquardt algorithm: implementation and theory", Numerical Analysis 1977, with the
// bounds handled by projection and an active set (variables at a bound whose gradient points
// outwards are held), as in Kanzow, Yamashita & Fukushima, JCAM 172 (2004).
#include "population/body_fit.h"

#include <LBFGSB.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "util/stopwatch.h"

namespace bodyfit::population {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// One body's least-squares problem: residuals r = [(m(θ)·scale − t) / sd ; w (θ − θ0)].
class Problem {
 public:
  Problem(const BodyJacobian& jac, const Measurer& measurer, const std::vector<double>& base,
          const std::vector<uint32_t>& free, const Targets& targets, const VectorXd& target,
          const VectorXd& prior, const VectorXd& priorWeight)
      : jac_(jac),
        measurer_(measurer),
        base_(base),
        free_(free),
        targets_(targets),
        target_(target),
        prior_(prior),
        w_(priorWeight) {}

  std::size_t measurements() const { return targets_.measurerIndex.size(); }
  std::size_t parameters() const { return free_.size(); }
  int evaluations() const { return evaluations_; }

  // Residuals and Jacobian at θ (right-hand columns); with `leftOf`, also the left-hand
  // columns of those variables in *Jleft. False when the body cannot be measured.
  bool evaluate(const VectorXd& theta, VectorXd& r, MatrixXd& J,
                const std::vector<Eigen::Index>* leftOf = nullptr, MatrixXd* Jleft = nullptr) {
    ++evaluations_;
    std::vector<double> s = base_;
    for (std::size_t k = 0; k < free_.size(); ++k)
      s[free_[k]] = theta[static_cast<Eigen::Index>(k)];
    std::vector<uint32_t> columns = free_;
    std::vector<bool> left(free_.size(), false);
    if (leftOf)
      for (Eigen::Index k : *leftOf) {
        columns.push_back(free_[k]);
        left.push_back(true);
      }
    auto mj = jac_.measurementJacobian(measurer_, s, columns,
                                       BodyJacobian::GirthGradient::kMovingCut, &left);
    if (!mj.isOk()) return false;
    const Eigen::Index m = static_cast<Eigen::Index>(measurements());
    const Eigen::Index n = static_cast<Eigen::Index>(parameters());
    const Eigen::Index e = leftOf ? static_cast<Eigen::Index>(leftOf->size()) : 0;
    r.resize(m + n);
    J.setZero(m + n, n);
    if (Jleft) Jleft->setZero(m + n, e);
    for (Eigen::Index i = 0; i < m; ++i) {
      const int row = targets_.measurerIndex[i];
      const double k = targets_.scale[i] / targets_.sd[i];
      r[i] = (mj.value().values[row] * targets_.scale[i] - target_[i]) / targets_.sd[i];
      J.row(i) = k * mj.value().jacobian.row(row).head(n);
      if (Jleft && e > 0) Jleft->row(i) = k * mj.value().jacobian.row(row).tail(e);
    }
    r.tail(n) = w_.cwiseProduct(theta - prior_);
    J.bottomRows(n).diagonal() = w_;
    if (Jleft)
      for (Eigen::Index q = 0; q < e; ++q) (*Jleft)(m + (*leftOf)[q], q) = w_[(*leftOf)[q]];
    return true;
  }

  double maxMeasurementResidual(const VectorXd& r) const {
    return r.head(static_cast<Eigen::Index>(measurements())).cwiseAbs().maxCoeff();
  }

 private:
  const BodyJacobian& jac_;
  const Measurer& measurer_;
  const std::vector<double>& base_;
  const std::vector<uint32_t>& free_;
  const Targets& targets_;
  const VectorXd& target_;
  const VectorXd& prior_;
  VectorXd w_;
  int evaluations_ = 0;
};

VectorXd clampTo(const VectorXd& x, const VectorXd& lo, const VectorXd& hi) {
  return x.cwiseMax(lo).cwiseMin(hi);
}

// Bounded Levenberg–Marquardt with kinks as breakpoints. Between two kinks (or a kink and a
// bound) every residual is smooth, so each variable is confined to its current piece in a step,
// like a bound, and a step that would cross a kink stops on it. A variable on a kink moves to
// the side whose one-sided derivative says the cost decreases there (right first, then left), or
// is held on the kink when neither does (a V-shaped minimum along it). Without this the
// right-hand Jacobian mispredicts every step that leaves a kink to the left, and the damping
// runs away (it did: stalls at 0.1–0.2 SD).
bool solveLm(Problem& problem, VectorXd theta, const VectorXd& lo, const VectorXd& hi,
             const std::vector<std::vector<double>>& kinks, int maxIterations, double acceptSd,
             VectorXd& outTheta, VectorXd& outR, int& iterations) {
  const Eigen::Index n = theta.size();
  theta = clampTo(theta, lo, hi);
  auto onKink = [&](const VectorXd& x) {
    std::vector<Eigen::Index> at;
    for (Eigen::Index k = 0; k < n; ++k)
      for (double kink : kinks[k])
        if (x[k] == kink && kink > lo[k] && kink < hi[k]) at.push_back(k);
    return at;
  };
  VectorXd r, rNew;
  MatrixXd J, JNew, Jl, JlNew;
  std::vector<Eigen::Index> at = onKink(theta), atNew;
  if (!problem.evaluate(theta, r, J, &at, &Jl)) return false;
  double cost = 0.5 * r.squaredNorm();
  double lambda = 1e-3;
  VectorXd pieceLo(n), pieceHi(n);
  for (iterations = 0; iterations < maxIterations;) {
    ++iterations;
    // Pieces and the columns that describe them.
    MatrixXd Jp = J;
    std::vector<bool> held(n, false);
    for (Eigen::Index k = 0; k < n; ++k) {
      pieceLo[k] = lo[k];
      pieceHi[k] = hi[k];
      for (double kink : kinks[k]) {
        if (kink <= lo[k] || kink >= hi[k]) continue;
        if (kink <= theta[k]) pieceLo[k] = std::max(pieceLo[k], kink);
        if (kink >= theta[k]) pieceHi[k] = std::min(pieceHi[k], kink);
      }
    }
    for (std::size_t q = 0; q < at.size(); ++q) {
      const Eigen::Index k = at[q];
      const double right = J.col(k).dot(r), left = Jl.col(static_cast<Eigen::Index>(q)).dot(r);
      double nextHi = hi[k], nextLo = lo[k];
      for (double kink : kinks[k]) {
        if (kink > theta[k] && kink < nextHi) nextHi = kink;
        if (kink < theta[k] && kink > nextLo) nextLo = kink;
      }
      if (right < 0) {
        pieceLo[k] = theta[k], pieceHi[k] = nextHi;
      } else if (left > 0) {
        pieceLo[k] = nextLo, pieceHi[k] = theta[k];
        Jp.col(k) = Jl.col(static_cast<Eigen::Index>(q));
      } else {
        held[k] = true;
      }
    }
    const VectorXd g = Jp.transpose() * r;
    const MatrixXd H = Jp.transpose() * Jp;
    std::vector<Eigen::Index> freeIdx;
    for (Eigen::Index k = 0; k < n; ++k) {
      const bool atLo = theta[k] <= pieceLo[k] && g[k] > 0;
      const bool atHi = theta[k] >= pieceHi[k] && g[k] < 0;
      if (!atLo && !atHi && !held[k]) freeIdx.push_back(k);
    }
    bool accepted = false;
    double decrease = 0;
    const auto f = static_cast<Eigen::Index>(freeIdx.size());
    while (!accepted && lambda < 1e10 && f > 0) {
      // Damped Gauss–Newton step on the free variables; a variable that would leave its piece
      // stops on the piece's end and the rest is re-solved with it fixed there, so one
      // iteration lands on the right face of the box instead of discovering it bound by bound.
      VectorXd step = VectorXd::Zero(n);
      std::vector<Eigen::Index> live = freeIdx;
      for (int pass = 0; pass < 8 && !live.empty(); ++pass) {
        const auto q = static_cast<Eigen::Index>(live.size());
        MatrixXd A(q, q);
        VectorXd b(q);
        for (Eigen::Index a = 0; a < q; ++a) {
          b[a] = -g[live[a]] - H.row(live[a]).dot(step);
          for (Eigen::Index c = 0; c < q; ++c) A(a, c) = H(live[a], live[c]);
          A(a, a) += lambda * std::max(H(live[a], live[a]), 1e-6);
        }
        const VectorXd d = A.ldlt().solve(b);
        std::vector<Eigen::Index> keep;
        for (Eigen::Index a = 0; a < q; ++a) {
          const Eigen::Index k = live[a];
          const double x = theta[k] + d[a];
          if (x < pieceLo[k] || x > pieceHi[k]) {
            step[k] = std::clamp(x, pieceLo[k], pieceHi[k]) - theta[k];
          } else {
            keep.push_back(k);
          }
        }
        if (keep.size() == live.size()) {
          for (Eigen::Index a = 0; a < q; ++a) step[live[a]] = d[a];
          break;
        }
        live = keep;
        if (pass == 7)  // give up refining: take the projected step for the rest
          for (Eigen::Index k : live) step[k] = 0;
      }
      const VectorXd trial = clampTo(theta + step, pieceLo, pieceHi);
      const VectorXd actual = trial - theta;
      if (actual.cwiseAbs().maxCoeff() < 1e-12) break;
      atNew = onKink(trial);
      if (problem.evaluate(trial, rNew, JNew, &atNew, &JlNew)) {
        const double newCost = 0.5 * rNew.squaredNorm();
        const double predicted = -(g.dot(actual) + 0.5 * actual.dot(H * actual));
        if (newCost < cost) {
          const double rho = predicted > 0 ? (cost - newCost) / predicted : 0;
          decrease = cost - newCost;
          theta = trial;
          r.swap(rNew);
          J.swap(JNew);
          Jl.swap(JlNew);
          at.swap(atNew);
          cost = newCost;
          accepted = true;
          lambda *= rho > 0.75 ? 0.2 : rho > 0.25 ? 0.5 : 2.0;
          lambda = std::max(lambda, 1e-9);
          break;
        }
      }
      lambda *= 8;
    }
    if (!accepted) break;
    // Done when the measurements are met well inside the acceptance threshold and the cost
    // (by then mostly the prior's pull) barely moves, or when nothing decreases any more.
    const double worst = problem.maxMeasurementResidual(r);
    if (worst < 0.2 * acceptSd && decrease < 1e-2 * cost) break;
    if (decrease < 1e-9 * cost + 1e-14) break;
  }
  outTheta = theta;
  outR = r;
  return true;
}

// L-BFGS-B (LBFGSpp) on ½‖r‖², gradient Jᵀr.
bool solveLbfgsb(Problem& problem, VectorXd theta, const VectorXd& lo, const VectorXd& hi,
                 int maxIterations, VectorXd& outTheta, VectorXd& outR, int& iterations) {
  LBFGSpp::LBFGSBParam<double> param;
  param.m = 10;
  param.epsilon = 1e-7;
  param.epsilon_rel = 1e-7;
  param.max_iterations = maxIterations;
  param.max_linesearch = 40;
  LBFGSpp::LBFGSBSolver<double> solver(param);
  bool failed = false;
  VectorXd r;
  MatrixXd J;
  auto f = [&](const VectorXd& x, VectorXd& grad) {
    if (!problem.evaluate(x, r, J)) {
      failed = true;
      grad = VectorXd::Zero(x.size());
      return 1e30;
    }
    grad = J.transpose() * r;
    return 0.5 * r.squaredNorm();
  };
  theta = clampTo(theta, lo, hi);
  double fx = 0;
  try {
    iterations = solver.minimize(f, theta, fx, lo, hi);
  } catch (const std::exception&) {
    // Line search failures end the run where it is (theta holds the last accepted point).
    iterations = maxIterations;
  }
  if (!problem.evaluate(theta, r, J) || failed) return false;
  outTheta = theta;
  outR = r;
  return true;
}

}  // namespace

FitOutcome fitOne(const FitContext& ctx, const Targets& targets, const VectorXd& target,
                  const VectorXd& prior, const VectorXd& features, Rng& rng) {
  const Stopwatch watch;
  Problem problem(*ctx.jac, *ctx.measurer, ctx.base, ctx.free, targets, target, prior,
                  ctx.priorWeight);
  FitOutcome best;
  double bestMax = std::numeric_limits<double>::infinity();
  VectorXd bestR;
  for (int start = 0; start <= ctx.options->restarts; ++start) {
    // Start 0: the warm start if there is one, else the prior; then the prior (cold); then
    // perturbed priors: within ±0.3 (macros ±0.15), in bounds.
    const bool warm = ctx.warm.size() > 0;
    VectorXd theta0 = prior;
    if (start == 0 && warm) theta0 = clampTo(ctx.warm.transpose() * features, ctx.lo, ctx.hi);
    if (start >= (warm ? 2 : 1))
      for (Eigen::Index k = 0; k < theta0.size(); ++k) {
        const double span = ctx.specs[k].hi - ctx.specs[k].lo <= 1.0 ? 0.15 : 0.3;
        theta0[k] += span * (2 * rng.uniform() - 1);
      }
    VectorXd theta, r;
    int iterations = 0;
    const bool ok =
        ctx.options->solver == Solver::kLevenbergMarquardt
            ? solveLm(problem, theta0, ctx.lo, ctx.hi, ctx.kinks, ctx.options->maxIterations,
                      ctx.options->acceptSd, theta, r, iterations)
            : solveLbfgsb(problem, theta0, ctx.lo, ctx.hi, ctx.options->maxIterations, theta, r,
                          iterations);
    best.stats.iterations += iterations;
    best.stats.starts = start + 1;
    if (!ok) continue;
    const double worst = problem.maxMeasurementResidual(r);
    if (worst < bestMax) {
      bestMax = worst;
      best.theta = theta;
      best.ok = true;
      bestR = r;
    }
    if (bestMax < ctx.options->acceptSd) break;
  }
  best.stats.evaluations = problem.evaluations();
  if (best.ok) {
    best.stats.maxResidualSd = bestMax;
    const auto m = static_cast<Eigen::Index>(problem.measurements());
    best.stats.rmsResidualSd = std::sqrt(bestR.head(m).squaredNorm() / static_cast<double>(m));
  }
  best.stats.seconds = watch.seconds();
  return best;
}

}  // namespace bodyfit::population
