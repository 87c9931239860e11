// Estimation from measurements (Wuhrer & Shu 2013, METHOD.md §2–4): conditional-Gaussian linear
// prediction, stage 1 L-BFGS on the PCA weights, stage 2 per-vertex refinement.
#include "bodyfit/estimate.h"

#include <LBFGS.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <optional>
#include <sstream>

#include "bodyfit/measure.h"
#include "bodyfit/refine.h"
#include "bodyfit/self_intersection.h"
#include "fit/untangle.h"

namespace bodyfit {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// ANSUR II extremes over both sexes (data/ansur2_stats.json), widened to 0.7 × min and
// 1.35 × max; upper_arm_circumference (not in ANSUR) from the MakeHuman population's range.
const struct {
  const char* name;
  double min, max;
} kRanges[] = {
    {"stature", 986, 2690},
    {"cervicale_height", 829, 2346},
    {"waist_height", 564, 1681},
    {"crotch_height", 427, 1392},
    {"knee_height", 242, 826},
    {"shoulder_breadth", 198, 660},
    {"hip_breadth", 185, 639},
    {"upper_arm_length", 174, 531},
    {"forearm_length", 118, 443},
    {"arm_length", 287, 957},
    {"back_waist_length", 242, 807},
    {"crotch_length", 331, 1079},
    {"head_circumference", 350, 857},
    {"neck_circumference", 193, 694},
    {"shoulder_circumference", 596, 1908},
    {"chest_circumference", 487, 1983},
    {"waist_circumference", 428, 1862},
    {"hip_circumference", 516, 1810},
    {"thigh_circumference", 288, 1175},
    {"calf_circumference", 186, 706},
    {"ankle_circumference", 109, 396},
    {"upper_arm_circumference", 150, 600},
    {"wrist_circumference", 87, 292},
    {"body_mass", 25, 195},
};

std::string formatNumber(double v) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << v;
  return s.str();
}

}  // namespace

const char* estimateStagesName(EstimateStages stages) {
  switch (stages) {
    case EstimateStages::kLinear:
      return "linear";
    case EstimateStages::kPca:
      return "pca";
    case EstimateStages::kFull:
      return "full";
  }
  return "full";
}

Result<EstimateStages> parseStages(const std::string& name) {
  for (EstimateStages s : {EstimateStages::kLinear, EstimateStages::kPca, EstimateStages::kFull})
    if (name == estimateStagesName(s)) return s;
  return Status(ErrorCode::kInvalidArgument,
                "stages '" + name + "' is not one of linear, pca, full");
}

Result<PlausibleRange> plausibleRange(const std::string& measurement) {
  for (const auto& r : kRanges)
    if (measurement == r.name) return PlausibleRange{r.min, r.max};
  return Status(ErrorCode::kInvalidArgument, "no plausible range for '" + measurement + "'");
}

namespace {

// A part built on first use, once, thread-safe. What only the pca and full stages need is built
// so, out of create(): a first (linear) body does not wait for it. In a cold wasm model load
// (node, profiled) the untangler and the row-major basis were ~100 of ~320 ms.
template <typename T>
class Lazy {
 public:
  template <typename Make>
  const T& get(Make&& make) const {
    std::call_once(once_, [&] {
      value_.emplace(make());
      ready_ = true;
    });
    return *value_;
  }
  bool ready() const { return ready_.load(); }

 private:
  mutable std::once_flag once_;
  mutable std::optional<T> value_;
  mutable std::atomic<bool> ready_{false};
};

}  // namespace

struct Estimator::Impl {
  explicit Impl(ShapeModel m) : model(std::move(m)) {}
  ShapeModel model;
  Mesh templateMesh;
  std::unique_ptr<Measurer> measurer;
  std::vector<double> allowance;  // per measurement (mm; kg for body_mass)

  // The basis again, row-major and in float (half the memory of a double copy): stage 1's
  // Jacobian reads it a vertex at a time. Float is enough for a search direction; every step is
  // re-measured on the exact body.
  using BasisRows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const BasisRows& basisRows() const {
    return basisRows_.get([&] { return BasisRows(model.basis().cast<float>()); });
  }

  // Null when the model's definitions lack the landmarks that bound the head, hands and feet.
  const fit::Untangler* untangler() const {
    return untangler_
        .get([&] {
          std::unique_ptr<fit::Untangler> u;
          auto exempt = contactExemptVertices(templateMesh, model.definitions());
          if (exempt.isOk())
            u = std::make_unique<fit::Untangler>(
                templateMesh, trianglesWithAllVertices(templateMesh, exempt.value()));
          return u;
        })
        .get();
  }

  // Stage 2's factored smoothness prior: most of what create() used to cost (measured 250 ms of
  // 330 natively, more in wasm), and the linear and pca stages do not need it.
  Result<const Refiner*> refiner() const {
    const Result<Refiner>& r =
        refiner_.get([&] { return Refiner::create(templateMesh, *measurer); });
    if (!r.isOk()) return r.status();
    return &r.value();
  }
  bool refinerReady() const { return refiner_.ready(); }

 private:
  Lazy<BasisRows> basisRows_;
  Lazy<std::unique_ptr<fit::Untangler>> untangler_;
  Lazy<Result<Refiner>> refiner_;
};

Result<Estimator> Estimator::create(const ShapeModel& model) { return create(ShapeModel(model)); }

Result<Estimator> Estimator::create(ShapeModel&& model) {
  auto impl = std::make_shared<Impl>(std::move(model));
  impl->templateMesh = impl->model.meanMesh();
  BODYFIT_ASSIGN_OR_RETURN(Measurer measurer,
                           Measurer::create(impl->templateMesh, impl->model.definitions()));
  impl->measurer = std::make_unique<Measurer>(std::move(measurer));
  for (const MeasurementDefinition& d : impl->model.definitions().measurements)
    impl->allowance.push_back(d.allowanceMm > 0 ? d.allowanceMm : 1.0);
  return Estimator(std::move(impl));
}

const ShapeModel& Estimator::model() const { return impl_->model; }
const Measurer& Estimator::measurer() const { return *impl_->measurer; }

namespace {

// Stage 1's energy on the PCA weights: Σ ((m_i(Aw + μ) − t_i) / allowance_i)² + γ Σ w_k²/σ_k².
class PcaEnergy {
 public:
  PcaEnergy(const Estimator::Impl& impl, const std::vector<int>& given,
            const std::vector<double>& targets, double priorWeight, double maxMahalanobis)
      : impl_(impl),
        given_(given),
        targets_(targets),
        priorWeight_(priorWeight),
        maxR2_(maxMahalanobis * maxMahalanobis) {}

  double operator()(const VectorXd& w, VectorXd& grad) {
    ++evaluations;
    const ShapeModel& model = impl_.model;
    const Mesh body = model.reconstruct(w);
    auto results = impl_.measurer->measureDetailed(body, true, false);
    grad = 2 * priorWeight_ * w.cwiseQuotient(model.variances());
    const double r2 = w.cwiseProduct(w).cwiseQuotient(model.variances()).sum();
    double energy = priorWeight_ * r2;
    if (maxR2_ > 0 && r2 > maxR2_) {  // the trust region: a quadratic wall outside r = max
      const double excess = r2 - maxR2_;
      energy += kWall * excess * excess;
      grad += 4 * kWall * excess * w.cwiseQuotient(model.variances());
    }
    if (!results.isOk()) {  // a plane missed the body: steer back with the prior alone
      failed = true;
      return energy + 1e12;
    }
    const MatrixXd& a = model.basis();
    VectorXd gx = VectorXd::Zero(a.rows());
    for (std::size_t j = 0; j < given_.size(); ++j) {
      const MeasurementResult& r = results.value()[given_[j]];
      const double s = impl_.allowance[given_[j]];
      const double residual = (r.value - targets_[j]) / s;
      energy += residual * residual;
      const double scale = 2 * residual / s;
      for (std::size_t e = 0; e < r.gradient.vertices.size(); ++e)
        gx.segment<3>(3 * r.gradient.vertices[e]) += scale * r.gradient.d[e];
    }
    grad += a.transpose() * gx;
    return energy;
  }

  int evaluations = 0;
  bool failed = false;

 private:
  const Estimator::Impl& impl_;
  const std::vector<int>& given_;
  const std::vector<double>& targets_;
  double priorWeight_;
  double maxR2_;
  static constexpr double kWall = 100;
};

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
                                     const std::vector<double>& targets,
                                     const EstimateOptions& options, double maxMahalanobis,
                                     VectorXd& w, bool& failed) {
  const ShapeModel& model = impl.model;
  const Eigen::Index k = model.basis().cols();
  const VectorXd invVar = model.variances().cwiseInverse();
  const double gamma = options.priorWeight, maxR2 = maxMahalanobis * maxMahalanobis;
  constexpr double kWall = 100;
  const std::size_t m = given.size();
  // The prior pulls towards `anchor`: the start (the conditional mean: stage 1 then only
  // corrects what the linear prediction missed) or the model's mean.
  const VectorXd anchor = options.priorAtStart ? w : VectorXd::Zero(k);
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
  for (int iteration = 0; iteration < options.pcaIterations && !done; ++iteration) {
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

double mahalanobis(const ShapeModel& model, const VectorXd& w) {
  return std::sqrt(w.cwiseProduct(w).cwiseQuotient(model.variances()).sum());
}

}  // namespace

namespace {

// A discarded pass's time and iterations, added to the estimate that is returned.
void addCost(const Estimate& from, Estimate& to) {
  to.timings.linearMs += from.timings.linearMs;
  to.timings.pcaMs += from.timings.pcaMs;
  to.timings.fullMs += from.timings.fullMs;
  to.timings.measureMs += from.timings.measureMs;
  to.timings.prepareMs += from.timings.prepareMs;
  to.pcaIterations += from.pcaIterations;
  to.refineIterations += from.refineIterations;
}

// What is left of a time budget (0: none was set), or nullopt when it has run out.
std::optional<double> budgetLeft(const EstimateOptions& options, Clock::time_point start) {
  if (options.timeBudgetMs <= 0) return 0.0;
  const double left = options.timeBudgetMs - msSince(start);
  if (left <= 0) return std::nullopt;
  return left;
}

}  // namespace

Result<Estimate> Estimator::estimate(const MeasurementValues& measurements,
                                     const EstimateOptions& options) const {
  const Clock::time_point start = Clock::now();
  BODYFIT_ASSIGN_OR_RETURN(Estimate first, estimateOnce(measurements, options));
  if (!options.retryCrossingsFromMean || !options.priorAtStart ||
      options.stages != EstimateStages::kFull || first.intersectingPairsAfter == 0)
    return backOffIfFolded(measurements, options, start, std::move(first));
  EstimateOptions again = options;
  again.priorAtStart = false;
  again.retryCrossingsFromMean = false;
  const std::optional<double> left = budgetLeft(options, start);
  if (!left) return first;
  again.timeBudgetMs = *left;
  auto second = estimateOnce(measurements, again);
  if (!second.isOk()) {
    if (second.status().code() == ErrorCode::kCancelled) return second.status();
    return backOffIfFolded(measurements, options, start, std::move(first));
  }
  auto met = [&](const Estimate& e) {
    int n = 0;
    for (const auto& [name, target] : e.requested) {
      const int i = impl_->model.measurementIndex(name);
      if (std::abs(e.achieved.at(name) - target) <= impl_->allowance[i]) ++n;
    }
    return n;
  };
  Estimate& retry = second.value();
  const bool keepRetry =
      retry.intersectingPairsAfter < first.intersectingPairsAfter && met(retry) >= met(first);
  Estimate& kept = keepRetry ? retry : first;
  kept.retriedFromMean = keepRetry;
  // Both passes ran: their time and iterations are the estimate's, whichever body is kept.
  addCost(keepRetry ? first : retry, kept);
  return backOffIfFolded(measurements, keepRetry ? again : options, start, std::move(kept));
}

Result<Estimate> Estimator::backOffIfFolded(const MeasurementValues& measurements,
                                            const EstimateOptions& options, Clock::time_point start,
                                            Estimate kept) const {
  if (!options.backOffFolds || !options.untangle || options.stages != EstimateStages::kFull ||
      kept.intersectingPairsAfter == 0)
    return kept;
  // The same pass again, now allowed to hold stage 2 back (it needs that pass's stage-1 body).
  EstimateOptions again = options;
  again.retryCrossingsFromMean = false;
  const std::optional<double> left = budgetLeft(options, start);
  if (!left) return kept;
  again.timeBudgetMs = *left;
  auto backedOff = estimateOnce(measurements, again, /*backOff=*/true);
  if (!backedOff.isOk()) {
    if (backedOff.status().code() == ErrorCode::kCancelled) return backedOff.status();
    return kept;
  }
  Estimate& out = backedOff.value();
  out.retriedFromMean = kept.retriedFromMean;
  addCost(kept, out);
  return std::move(out);
}

namespace {

// The steps of estimateOnce, each out of line ([[gnu::noinline]]). Inlined, estimateOnce was one
// 49 KB wasm function, and V8 compiles a function as a whole, in time growing faster than its
// size: ~30 ms of baseline compile inside the first estimate, and ~370 ms of optimising compile
// competing with the rest of a first page load (Chromium trace, 2 cores).

struct Requests {
  std::vector<int> given;  // measurement indices, in the order of `targets`
  std::vector<double> targets;
};

Status cancelled() { return Status(ErrorCode::kCancelled, "estimate cancelled by the caller"); }

std::string measurementList(const ShapeModel& model) {
  std::string names;
  for (const std::string& n : model.measurementNames()) names += (names.empty() ? "" : ", ") + n;
  return names;
}

/** The requests as model indices; an unknown name or an implausible value is an error. */
[[gnu::noinline]] Result<Requests> readRequests(const ShapeModel& model,
                                                const MeasurementValues& measurements) {
  if (measurements.empty())
    return Status(ErrorCode::kInvalidArgument,
                  "no measurements given: give at least one of " + measurementList(model));
  Requests r;
  for (const auto& [name, value] : measurements) {
    const int index = model.measurementIndex(name);
    if (index < 0)
      return Status(ErrorCode::kInvalidArgument,
                    "unknown measurement '" + name + "'; valid names: " + measurementList(model));
    BODYFIT_ASSIGN_OR_RETURN(PlausibleRange range, plausibleRange(name));
    const char* unit = name == "body_mass" ? " kg" : " mm";
    if (!std::isfinite(value) || value < range.min || value > range.max)
      return Status(ErrorCode::kMeasurementOutOfRange,
                    name + " = " + (std::isfinite(value) ? formatNumber(value) : "not a number") +
                        unit + " is outside its plausible range [" + formatNumber(range.min) +
                        ", " + formatNumber(range.max) + "]" + unit);
    r.given.push_back(index);
    r.targets.push_back(value);
  }
  return r;
}

/**
 * Stage 1's start: the conditional mean with the requested values taken as noisy observations
 * (Σ_SS + diag(τ²), τ = observationNoise × allowance). Real measurement vectors disagree with the
 * model's measurement manifold by more than its tiny ridge allows, and the exact conditional
 * then extrapolates along directions the population barely varies in.
 */
[[gnu::noinline]] VectorXd robustStart(const Estimator::Impl& impl, const Requests& r,
                                       const EstimateOptions& options, const VectorXd& weights) {
  VectorXd start = weights;
  if (options.stages == EstimateStages::kLinear || options.observationNoise <= 0) return start;
  const ShapeModel& model = impl.model;
  const Eigen::Index k = static_cast<Eigen::Index>(model.components());
  const MatrixXd& cov = model.jointCovariance();
  const VectorXd& mean = model.jointMean();
  std::vector<Eigen::Index> idx;
  for (int g : r.given) idx.push_back(k + g);
  MatrixXd sss = cov(idx, idx);
  VectorXd ds(static_cast<Eigen::Index>(idx.size()));
  for (std::size_t a = 0; a < idx.size(); ++a) {
    const double tau = options.observationNoise * impl.allowance[r.given[a]];
    sss(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(a)) += tau * tau;
    ds[static_cast<Eigen::Index>(a)] = r.targets[a] - mean[idx[a]];
  }
  const VectorXd robust = mean.head(k) + cov(Eigen::seqN(0, k), idx) * sss.ldlt().solve(ds);
  if (robust.allFinite()) start = robust;
  const double radius = mahalanobis(model, start);
  if (options.maxMahalanobis > 0 && radius > options.maxMahalanobis)
    start *= options.maxMahalanobis / radius;
  return start;
}

/** Stage 1 as the paper has it: L-BFGS on E_m (+ the prior), from the linear prediction. */
[[gnu::noinline]] void runStage1Lbfgs(const Estimator::Impl& impl, const Requests& r,
                                      const EstimateOptions& options, VectorXd& weights,
                                      Estimate& out) {
  LBFGSpp::LBFGSParam<double> param;
  param.max_iterations = options.pcaIterations;
  param.epsilon = 1e-6;
  param.past = 2;
  param.delta = 1e-7;
  LBFGSpp::LBFGSSolver<double> solver(param);
  PcaEnergy energy(impl, r.given, r.targets, options.priorWeight, options.maxMahalanobis);
  double fx = 0;
  VectorXd w = weights;
  try {  // LBFGSpp reports line-search trouble by throwing; the last iterate is still usable
    out.pcaIterations = solver.minimize(energy, w, fx);
  } catch (const std::exception&) {
    out.warnings.push_back("stage 1 stopped early (line search); its last iterate is used");
  }
  if (w.allFinite() && !energy.failed) weights = w;
}

/** Stage 1: `weights` become its result (left as they are when it fails). */
void runStage1(const Estimator::Impl& impl, const Requests& r, const EstimateOptions& options,
               const VectorXd& start, VectorXd& weights, Estimate& out) {
  const Clock::time_point t0 = Clock::now();
  if (options.pcaSolver == PcaSolver::kGaussNewton) {
    VectorXd w = start;
    bool failed = false;
    out.pcaIterations =
        pcaGaussNewton(impl, r.given, r.targets, options, options.maxMahalanobis, w, failed);
    if (w.allFinite() && !failed) weights = w;
  } else {
    runStage1Lbfgs(impl, r, options, weights, out);
  }
  out.timings.pcaMs = msSince(t0);
}

/**
 * Pushes apart the triangles of out.mesh that cross. The push can move a girth's plane onto
 * another loop (a neck read 206 mm off on ANSUR II): it is kept only if no request ends further
 * from its target than the allowance or than it was before. False when it was not kept.
 */
[[gnu::noinline]] bool untangleBody(const Estimator::Impl& impl, const Requests& r,
                                    const EstimateOptions& options, Estimate& out) {
  const fit::Untangler* untangler = options.untangle ? impl.untangler() : nullptr;
  if (!untangler) return true;
  Mesh untangled = out.mesh;
  const fit::UntangleReport u = untangler->untangle(untangled);
  out.intersectingPairsBefore = out.intersectingPairsAfter = u.pairsBefore;
  if (u.pairsBefore == 0) return true;
  auto before = impl.measurer->measure(out.mesh);
  auto after = impl.measurer->measure(untangled);
  bool keep = before.isOk() && after.isOk();
  for (std::size_t j = 0; keep && j < r.given.size(); ++j) {
    const int i = r.given[j];
    const double was = std::abs(before.value()[i] - r.targets[j]);
    const double is = std::abs(after.value()[i] - r.targets[j]);
    keep = is <= std::max(was, impl.allowance[i]);
  }
  if (keep) {
    out.mesh = std::move(untangled);
    out.intersectingPairsAfter = u.pairsAfter;
    out.untangleMoveMm = u.maxMoveMm;
  }
  return keep;
}

void warnIfCrossing(bool untangled, Estimate& out) {
  if (out.intersectingPairsAfter > 0)
    out.warnings.push_back(
        "the body passes through itself: " + std::to_string(out.intersectingPairsAfter) +
        " pairs of triangles cross" +
        (untangled ? " after untangling" : " (untangling moved a measurement)"));
}

/**
 * EstimateOptions::backOffFolds: out.mesh (the refined body, untangled) crosses itself more than
 * `base` (the linear body) does, so it is replaced by the body with the largest share of the
 * change from `base` whose untangled body crosses no more. With no share of it, that is `base`
 * untangled, which crosses no more than before by construction.
 */
[[gnu::noinline]] void backOffFolds(const Estimator::Impl& impl, const Mesh& base, Estimate& out) {
  const fit::Untangler* untangler = impl.untangler();
  if (!untangler) return;
  const std::size_t basePairs = untangler->countPairs(base);
  if (out.intersectingPairsAfter <= basePairs) return;
  const std::size_t fullPairs = out.intersectingPairsAfter;
  const Mesh full = out.mesh;
  struct Candidate {
    Mesh body;
    fit::UntangleReport report;
  };
  auto untangledAt = [&](double share) {
    Candidate c{base, {}};
    for (std::size_t i = 0; i < c.body.positions.size(); ++i)
      c.body.positions[i] += static_cast<float>(share * (full.positions[i] - base.positions[i]));
    c.report = untangler->untangle(c.body);
    return c;
  };
  // Bisection on the share, 1/16 apart: share 0 crosses no more than the base, share 1 does.
  double lo = 0, hi = 1;
  std::optional<Candidate> best;
  for (int step = 0; step < 4; ++step) {
    const double mid = (lo + hi) / 2;
    Candidate c = untangledAt(mid);
    if (c.report.pairsAfter <= basePairs) {
      lo = mid;
      best = std::move(c);
    } else {
      hi = mid;
    }
  }
  if (!best) best = untangledAt(0);
  out.mesh = std::move(best->body);
  out.stage2Share = lo;
  out.intersectingPairsBefore = best->report.pairsBefore;
  out.intersectingPairsAfter = best->report.pairsAfter;
  out.untangleMoveMm = best->report.maxMoveMm;
  out.warnings.push_back("the refinement was held at " + formatNumber(100 * lo) +
                         " % of its change from the linear body: all of it folded the surface (" +
                         std::to_string(fullPairs) + " crossing triangle pairs, the linear body " +
                         std::to_string(basePairs) + ")");
}

int metWithinAllowance(const Estimator::Impl& impl, const Refinement& r) {
  int n = 0;
  for (const RefinedMeasurement& m : r.requested)
    if (std::abs(m.error) <= impl.allowance[m.measurement]) ++n;
  return n;
}

/**
 * Stage 2's solve of every request, and when it leaves some unmet, a second solve without them.
 * Measurements that cannot all be met together (a kinked geodesic that has run out of
 * straightening, or ANSUR's sleeve outseam shorter than the two arm segments it spans) make the
 * constrained solve spread the misfit over their neighbours. The second solve drops the unmet
 * geodesics (fixed vertex paths: the ones that run out of ways to change) or, with none, every
 * unmet request, and is kept unless it meets fewer requests within their allowance.
 */
[[gnu::noinline]] Result<Refinement> refineRequests(const Estimator::Impl& impl,
                                                    const Refiner& refiner, const Requests& r,
                                                    const EstimateOptions& options,
                                                    Clock::time_point start, RefineOptions& ro,
                                                    const Mesh& body) {
  std::vector<RefineTarget> targets;
  for (std::size_t j = 0; j < r.given.size(); ++j) targets.push_back({r.given[j], r.targets[j]});
  auto refined = refiner.refine(body, targets, ro);
  if (!options.retryWithoutUnmet || !refined.isOk() ||
      refined.value().stop == RefineStop::kCancelled || refined.value().converged ||
      refined.value().requested.size() <= 1)
    return refined;
  const auto& defs = impl.model.definitions().measurements;
  auto unmet = [&](const RefinedMeasurement& m) {
    return std::abs(m.error) > impl.allowance[m.measurement];
  };
  bool geodesicUnmet = false;
  for (const RefinedMeasurement& m : refined.value().requested)
    if (unmet(m) && defs[m.measurement].kind == MeasurementKind::kGeodesic) geodesicUnmet = true;
  std::vector<RefineTarget> kept;
  for (const RefinedMeasurement& m : refined.value().requested)
    if (!unmet(m) || (geodesicUnmet && defs[m.measurement].kind != MeasurementKind::kGeodesic))
      kept.push_back({m.measurement, m.target});
  if (kept.empty() || kept.size() >= refined.value().requested.size()) return refined;
  if (options.timeBudgetMs > 0)
    ro.timeBudgetMs = std::max(1.0, options.timeBudgetMs - msSince(start));
  auto second = refiner.refine(body, kept, ro);
  if (!second.isOk() || second.value().stop == RefineStop::kCancelled) return refined;
  // Score the retry on every request, the dropped ones included.
  Refinement& r2 = second.value();
  std::vector<RefinedMeasurement> all;
  for (const RefineTarget& t : targets) {
    RefinedMeasurement m;
    m.measurement = t.measurement;
    m.target = t.value;
    m.achieved = r2.values[t.measurement];
    m.error = m.achieved - m.target;
    all.push_back(m);
  }
  r2.requested = all;
  // At equal counts the retry wins: the first solve's partial progress on an unmet geodesic is
  // bought with a spike (measured: a 25 mm bump at the elbow straightening the arm path, against
  // ≤ 2 mm without it) and meets nothing more.
  if (metWithinAllowance(impl, r2) < metWithinAllowance(impl, refined.value())) return refined;
  r2.iterations += refined.value().iterations;
  return second;
}

/**
 * Stage 2 on out.mesh, then untangled (and, given `backOffTo`, held back towards that body if
 * the result crosses itself more); kCancelled when the caller cancelled.
 */
[[gnu::noinline]] Status runStage2(const Estimator::Impl& impl, const Requests& r,
                                   const EstimateOptions& options, Clock::time_point start,
                                   const Mesh* backOffTo, Estimate& out) {
  const Clock::time_point t0 = Clock::now();
  RefineOptions ro;
  ro.method =
      options.usePaperEnergy ? RefineMethod::kPaperLbfgs : RefineMethod::kConstrainedGaussNewton;
  ro.lambda = options.lambda;
  ro.maxOuterIterations = options.refineIterations;
  if (options.timeBudgetMs > 0)
    ro.timeBudgetMs = std::max(1.0, options.timeBudgetMs - msSince(start));
  if (options.progress) ro.cancel = [&] { return !options.progress("full", 0.5); };
  const Clock::time_point prepareStart = Clock::now();
  const bool prepared = impl.refinerReady();
  BODYFIT_ASSIGN_OR_RETURN(const Refiner* refiner, impl.refiner());
  if (!prepared) out.timings.prepareMs = msSince(prepareStart);
  auto refined = refineRequests(impl, *refiner, r, options, start, ro, out.mesh);
  if (refined.isOk()) {
    if (refined.value().stop == RefineStop::kCancelled) return cancelled();
    out.mesh = std::move(refined.value().mesh);
    out.refineIterations = refined.value().iterations;
    out.refineStop = refined.value().stop;
    out.refineDisplacement = refined.value().displacement;
  } else {
    out.warnings.push_back("stage 2 could not refine the body: " + refined.status().message());
  }
  const bool untangled = untangleBody(impl, r, options, out);
  if (backOffTo && options.untangle && out.intersectingPairsAfter > 0) {
    backOffFolds(impl, *backOffTo, out);
    // The displacement is scaled by the share (the edge stretch only approximately).
    DisplacementStats& d = out.refineDisplacement;
    for (double* v :
         {&d.meanMm, &d.maxMm, &d.maxLaplacianMm, &d.maxEdgeDifferenceMm, &d.maxEdgeStretch})
      *v *= out.stage2Share;
  }
  warnIfCrossing(untangled || out.stage2Share < 1, out);
  out.timings.fullMs = msSince(t0) - out.timings.prepareMs;
  return Status();
}

/** Measures the final body: achieved values, a warning per unmet request, predictions. */
[[gnu::noinline]] Status reportAchieved(const Estimator::Impl& impl, const Requests& r,
                                        const Conditional& linear, Estimate& out) {
  const Clock::time_point t0 = Clock::now();
  auto achieved = impl.measurer->measure(out.mesh);
  out.timings.measureMs = msSince(t0);
  if (!achieved.isOk()) return achieved.status();
  const std::vector<std::string> names = impl.model.measurementNames();
  for (std::size_t i = 0; i < names.size(); ++i) out.achieved[names[i]] = achieved.value()[i];
  out.converged = true;
  for (std::size_t j = 0; j < r.given.size(); ++j) {
    const std::string& name = names[r.given[j]];
    out.requested[name] = r.targets[j];
    const double value = achieved.value()[r.given[j]];
    const double error = value - r.targets[j];
    if (std::abs(error) > impl.allowance[r.given[j]]) {
      out.converged = false;
      const char* unit = name == "body_mass" ? " kg" : " mm";
      out.warnings.push_back(name + " could not be met: the body has " + formatNumber(value) +
                             unit + ", " + formatNumber(std::abs(error)) + unit +
                             (error < 0 ? " less" : " more") + " than the requested " +
                             formatNumber(r.targets[j]) + unit);
    }
  }
  for (std::size_t i = 0; i < names.size(); ++i)
    if (!out.requested.count(names[i]))
      out.predicted[names[i]] = {linear.measurementMean[static_cast<Eigen::Index>(i)],
                                 linear.measurementSd[static_cast<Eigen::Index>(i)]};
  return Status();
}

}  // namespace

Result<Estimate> Estimator::estimateOnce(const MeasurementValues& measurements,
                                         const EstimateOptions& options, bool backOff) const {
  const Impl& impl = *impl_;
  const ShapeModel& model = impl.model;
  const Clock::time_point start = Clock::now();
  BODYFIT_ASSIGN_OR_RETURN(const Requests r, readRequests(model, measurements));
  auto keepGoing = [&](const char* stage, double progress) {
    return !options.progress || options.progress(stage, progress);
  };
  Estimate out;
  auto keepStage = [&](EstimateStages stage, const Mesh& mesh) {
    if (!options.keepStages) return;
    auto values = impl.measurer->measure(mesh);
    out.stageBodies.push_back(
        {stage, mesh, values.isOk() ? values.value() : std::vector<double>()});
  };

  const Conditional linear = conditionOnMeasurements(
      model, r.given, Eigen::Map<const VectorXd>(r.targets.data(), r.targets.size()));
  out.timings.linearMs = msSince(start);
  VectorXd weights = linear.weights;
  out.linearMahalanobis = mahalanobis(model, weights);
  if (options.maxMahalanobis > 0 && out.linearMahalanobis > options.maxMahalanobis) {
    weights *= options.maxMahalanobis / out.linearMahalanobis;
    out.warnings.push_back(
        "the requested measurements lie far outside the training population (Mahalanobis "
        "distance " +
        formatNumber(out.linearMahalanobis) +
        " of the linear prediction): the model's part of "
        "the body was held at distance " +
        formatNumber(options.maxMahalanobis) + " and the per-vertex refinement makes up the rest");
  }
  if (!keepGoing("linear", 1)) return cancelled();
  const VectorXd start1 = robustStart(impl, r, options, weights);
  const Mesh linearBody = backOff ? model.reconstruct(weights) : Mesh{};
  if (options.keepStages) keepStage(EstimateStages::kLinear, model.reconstruct(weights));

  if (options.stages != EstimateStages::kLinear) {
    runStage1(impl, r, options, start1, weights, out);
    if (!keepGoing("pca", 1)) return cancelled();
  }
  out.pcaMahalanobis = mahalanobis(model, weights);
  out.mesh = model.reconstruct(weights);
  // The last stage's body is untangled (not the linear one: the live path stays ~1 ms).
  if (options.stages == EstimateStages::kPca) {
    const Clock::time_point t0 = Clock::now();
    warnIfCrossing(untangleBody(impl, r, options, out), out);
    out.timings.pcaMs += msSince(t0);
  }
  if (options.stages != EstimateStages::kLinear) keepStage(EstimateStages::kPca, out.mesh);

  if (options.stages == EstimateStages::kFull) {
    BODYFIT_RETURN_IF_ERROR(
        runStage2(impl, r, options, start, backOff ? &linearBody : nullptr, out));
    if (!keepGoing("full", 1)) return cancelled();
    keepStage(EstimateStages::kFull, out.mesh);
  }
  BODYFIT_RETURN_IF_ERROR(reportAchieved(impl, r, linear, out));
  return out;
}

}  // namespace bodyfit
