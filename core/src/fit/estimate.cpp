// Estimation from measurements (Wuhrer & Shu 2013, METHOD.md §2–4): conditional-Gaussian linear
// prediction, stage 1 L-BFGS on the PCA weights, stage 2 per-vertex refinement.
#include "bodyfit/estimate.h"

#include <LBFGS.h>

#include <chrono>
#include <cmath>
#include <sstream>

#include "bodyfit/measure.h"
#include "bodyfit/refine.h"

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

struct Estimator::Impl {
  explicit Impl(const ShapeModel& m) : model(m) {}
  ShapeModel model;
  Mesh templateMesh;
  std::unique_ptr<Measurer> measurer;
  std::unique_ptr<Refiner> refiner;
  std::vector<double> allowance;  // per measurement (mm; kg for body_mass)
};

Result<Estimator> Estimator::create(const ShapeModel& model) {
  auto impl = std::make_shared<Impl>(model);
  impl->templateMesh = model.meanMesh();
  BODYFIT_ASSIGN_OR_RETURN(Measurer measurer,
                           Measurer::create(impl->templateMesh, model.definitions()));
  impl->measurer = std::make_unique<Measurer>(std::move(measurer));
  BODYFIT_ASSIGN_OR_RETURN(Refiner refiner, Refiner::create(impl->templateMesh, *impl->measurer));
  impl->refiner = std::make_unique<Refiner>(std::move(refiner));
  for (const MeasurementDefinition& d : model.definitions().measurements)
    impl->allowance.push_back(d.allowanceMm > 0 ? d.allowanceMm : 1.0);
  return Estimator(std::move(impl));
}

const ShapeModel& Estimator::model() const { return impl_->model; }

namespace {

// Stage 1's energy on the PCA weights: Σ ((m_i(Aw + μ) − t_i) / allowance_i)² + γ Σ w_k²/σ_k².
class PcaEnergy {
 public:
  PcaEnergy(const Estimator::Impl& impl, const std::vector<int>& given,
            const std::vector<double>& targets, double priorWeight)
      : impl_(impl), given_(given), targets_(targets), priorWeight_(priorWeight) {}

  double operator()(const VectorXd& w, VectorXd& grad) {
    ++evaluations;
    const ShapeModel& model = impl_.model;
    const Mesh body = model.reconstruct(w);
    auto results = impl_.measurer->measureDetailed(body, true, false);
    grad = 2 * priorWeight_ * w.cwiseQuotient(model.variances());
    double energy = priorWeight_ * w.cwiseProduct(w).cwiseQuotient(model.variances()).sum();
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
};

}  // namespace

Result<Estimate> Estimator::estimate(const MeasurementValues& measurements,
                                     const EstimateOptions& options) const {
  const ShapeModel& model = impl_->model;
  const Clock::time_point start = Clock::now();
  if (measurements.empty())
    return Status(
        ErrorCode::kInvalidArgument, "no measurements given: give at least one of " + [&] {
          std::string names;
          for (const std::string& n : model.measurementNames())
            names += (names.empty() ? "" : ", ") + n;
          return names;
        }());
  std::vector<int> given;
  std::vector<double> targets;
  for (const auto& [name, value] : measurements) {
    const int index = model.measurementIndex(name);
    if (index < 0) {
      std::string names;
      for (const std::string& n : model.measurementNames())
        names += (names.empty() ? "" : ", ") + n;
      return Status(ErrorCode::kInvalidArgument,
                    "unknown measurement '" + name + "'; valid names: " + names);
    }
    BODYFIT_ASSIGN_OR_RETURN(PlausibleRange range, plausibleRange(name));
    const char* unit = name == "body_mass" ? " kg" : " mm";
    if (!std::isfinite(value) || value < range.min || value > range.max)
      return Status(ErrorCode::kMeasurementOutOfRange,
                    name + " = " + (std::isfinite(value) ? formatNumber(value) : "not a number") +
                        unit + " is outside its plausible range [" + formatNumber(range.min) +
                        ", " + formatNumber(range.max) + "]" + unit);
    given.push_back(index);
    targets.push_back(value);
  }
  auto keepGoing = [&](const char* stage, double progress) {
    return !options.progress || options.progress(stage, progress);
  };
  auto cancelled = [] { return Status(ErrorCode::kCancelled, "estimate cancelled by the caller"); };

  Estimate out;
  const Conditional linear = conditionOnMeasurements(
      model, given, Eigen::Map<const VectorXd>(targets.data(), targets.size()));
  out.timings.linearMs = msSince(start);
  VectorXd weights = linear.weights;
  if (!keepGoing("linear", 1)) return cancelled();

  if (options.stages != EstimateStages::kLinear) {
    const Clock::time_point t0 = Clock::now();
    LBFGSpp::LBFGSParam<double> param;
    param.max_iterations = options.pcaIterations;
    param.epsilon = 1e-6;
    param.past = 2;
    param.delta = 1e-7;
    LBFGSpp::LBFGSSolver<double> solver(param);
    PcaEnergy energy(*impl_, given, targets, options.priorWeight);
    double fx = 0;
    VectorXd w = weights;
    try {  // LBFGSpp reports line-search trouble by throwing; the last iterate is still usable
      out.pcaIterations = solver.minimize(energy, w, fx);
    } catch (const std::exception&) {
      out.warnings.push_back("stage 1 stopped early (line search); its last iterate is used");
    }
    if (w.allFinite() && !energy.failed) weights = w;
    out.timings.pcaMs = msSince(t0);
    if (!keepGoing("pca", 1)) return cancelled();
  }
  out.mesh = model.reconstruct(weights);

  if (options.stages == EstimateStages::kFull) {
    const Clock::time_point t0 = Clock::now();
    std::vector<RefineTarget> refineTargets;
    for (std::size_t j = 0; j < given.size(); ++j) refineTargets.push_back({given[j], targets[j]});
    RefineOptions ro;
    ro.method =
        options.usePaperEnergy ? RefineMethod::kPaperLbfgs : RefineMethod::kConstrainedGaussNewton;
    ro.lambda = options.lambda;
    ro.maxOuterIterations = options.refineIterations;
    if (options.timeBudgetMs > 0)
      ro.timeBudgetMs = std::max(1.0, options.timeBudgetMs - msSince(start));
    if (options.progress) ro.cancel = [&] { return !options.progress("full", 0.5); };
    auto refined = impl_->refiner->refine(out.mesh, refineTargets, ro);
    if (refined.isOk()) {
      if (refined.value().stop == RefineStop::kCancelled) return cancelled();
      out.mesh = std::move(refined.value().mesh);
      out.refineIterations = refined.value().iterations;
    } else {
      out.warnings.push_back("stage 2 could not refine the body: " + refined.status().message());
    }
    out.timings.fullMs = msSince(t0);
    if (!keepGoing("full", 1)) return cancelled();
  }

  const Clock::time_point t0 = Clock::now();
  auto achieved = impl_->measurer->measure(out.mesh);
  out.timings.measureMs = msSince(t0);
  if (!achieved.isOk()) return achieved.status();
  const std::vector<std::string> names = model.measurementNames();
  for (std::size_t i = 0; i < names.size(); ++i) out.achieved[names[i]] = achieved.value()[i];
  out.converged = true;
  for (std::size_t j = 0; j < given.size(); ++j) {
    const std::string& name = names[given[j]];
    out.requested[name] = targets[j];
    const double error = achieved.value()[given[j]] - targets[j];
    if (std::abs(error) > impl_->allowance[given[j]]) {
      out.converged = false;
      const char* unit = name == "body_mass" ? " kg" : " mm";
      out.warnings.push_back(
          name + " could not be met: the body has " + formatNumber(achieved.value()[given[j]]) +
          unit + ", " + formatNumber(std::abs(error)) + unit + (error < 0 ? " less" : " more") +
          " than the requested " + formatNumber(targets[j]) + unit);
    }
  }
  for (std::size_t i = 0; i < names.size(); ++i)
    if (!out.requested.count(names[i]))
      out.predicted[names[i]] = {linear.measurementMean[static_cast<Eigen::Index>(i)],
                                 linear.measurementSd[static_cast<Eigen::Index>(i)]};
  return out;
}

}  // namespace bodyfit
