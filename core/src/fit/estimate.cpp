// Estimation from measurements (Wuhrer & Shu 2013, docs/method.md §2–4): conditional-Gaussian
// linear prediction, stage 1 on the PCA weights (fit/stage1.h), stage 2 per-vertex refinement, then
// untangling, the crossing retry and the back-off.
#include "bodyfit/estimate.h"

#include <cmath>
#include <optional>
#include <sstream>

#include "fit/estimator_impl.h"
#include "fit/stage1.h"
#include "util/text.h"

namespace bodyfit {

using Eigen::VectorXd;

using fit::Clock;
using fit::mahalanobis;
using fit::msSince;
using fit::Requests;

namespace {

std::string formatNumber(double v) { return messageNumber(v); }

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

using fit::Tuning;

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

// The steps of a pass, each out of line ([[gnu::noinline]]). Inlined, the pass was one 49 KB
// wasm function, and V8 compiles a function as a whole: its baseline compile took ~30 ms inside
// the first estimate (node, --trace-wasm-compilation-times), ~6 ms split.

Status cancelled() { return Status(ErrorCode::kCancelled, "estimate cancelled by the caller"); }

bool keepGoing(const EstimateOptions& options, const char* stage, double progress) {
  return !options.progress || options.progress(stage, progress);
}

// EstimateOptions::keepStages: the body after `stage`, measured.
void keepStage(const Estimator::Impl& impl, const EstimateOptions& options, EstimateStages stage,
               const Mesh& mesh, Estimate& out) {
  if (!options.keepStages) return;
  auto values = impl.measurer->measure(mesh);
  out.stageBodies.push_back({stage, mesh, values.isOk() ? values.value() : std::vector<double>()});
}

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
    const PlausibleRange range = model.plausibleRange(static_cast<std::size_t>(index));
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
 * Pushes apart the triangles of out.mesh that cross. The push can move a girth's plane onto
 * another loop (a neck read 206 mm off on ANSUR II): it is kept only if every request ends
 * within its allowance or no further from its target than before. False when it was not kept.
 */
[[gnu::noinline]] bool untangleBody(const Estimator::Impl& impl, const Requests& r,
                                    const Tuning& tuning, Estimate& out) {
  const fit::Untangler* untangler = tuning.untangle ? impl.untangler() : nullptr;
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
    keep = is <= was || impl.withinAllowance(i, is);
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
 * The back-off (fallback 3 of Estimator::estimate): out.mesh (the refined body, untangled)
 * crosses itself more than `base` (the linear body) does, so it is replaced by the body with the
 * largest share of the change from `base` whose untangled body crosses no more. With no share of
 * it, that is `base` untangled, which crosses no more than before by construction.
 */
[[gnu::noinline]] void backOffFolds(const Estimator::Impl& impl, const Mesh& base, Estimate& out) {
  const fit::Untangler* untangler = impl.untangler();
  if (!untangler) return;
  const std::size_t basePairs = untangler->countPairs(base);
  if (out.intersectingPairsAfter <= basePairs) return;
  const std::size_t fullPairs = out.intersectingPairsAfter;
  const Mesh& full = out.mesh;  // replaced only once the best share is chosen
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
  out.refinementShare = lo;
  out.intersectingPairsBefore = best->report.pairsBefore;
  out.intersectingPairsAfter = best->report.pairsAfter;
  out.untangleMoveMm = best->report.maxMoveMm;
  out.warnings.push_back("the refinement was held at " + formatNumber(100 * lo) +
                         " % of its change from the linear body: all of it folded the surface (" +
                         std::to_string(fullPairs) + " crossing triangle pairs, the linear body " +
                         std::to_string(basePairs) + ")");
}

/**
 * The linear stage and stage 1 of a pass, and a pca estimate's untangling: out.mesh becomes the
 * last stage's body and, when `wantLinearBody` or keepStages, `linearBody` the linear one.
 * Returns the linear conditional (its predictions are reported); kCancelled when the caller
 * cancelled.
 */
[[gnu::noinline]] Result<Conditional> runLinearAndStage1(const Estimator::Impl& impl,
                                                         const Requests& r,
                                                         const EstimateOptions& options,
                                                         const Tuning& tuning, bool wantLinearBody,
                                                         Mesh& linearBody, Estimate& out) {
  const ShapeModel& model = impl.model;
  const Clock::time_point start = Clock::now();
  Conditional linear = conditionOnMeasurements(
      model, r.given, Eigen::Map<const VectorXd>(r.targets.data(), r.targets.size()));
  out.timings.linearMs = msSince(start);
  VectorXd weights = linear.weights;
  out.linearMahalanobis = mahalanobis(model, weights);
  if (tuning.maxMahalanobis > 0 && out.linearMahalanobis > tuning.maxMahalanobis) {
    weights *= tuning.maxMahalanobis / out.linearMahalanobis;
    out.warnings.push_back(
        "the requested measurements lie far outside the training population (Mahalanobis "
        "distance " +
        formatNumber(out.linearMahalanobis) +
        " of the linear prediction): the model's part of "
        "the body was held at distance " +
        formatNumber(tuning.maxMahalanobis) + " and the per-vertex refinement makes up the rest");
  }
  if (!keepGoing(options, "linear", 1)) return cancelled();
  if (wantLinearBody || options.keepStages) linearBody = model.reconstruct(weights);
  keepStage(impl, options, EstimateStages::kLinear, linearBody, out);
  if (options.stages != EstimateStages::kLinear) {
    fit::runStage1(impl, r, tuning, fit::robustStart(impl, r, tuning, weights), weights, out);
    if (!keepGoing(options, "pca", 1)) return cancelled();
  }
  out.pcaMahalanobis = mahalanobis(model, weights);
  out.mesh = model.reconstruct(weights);
  // The last stage's body is untangled (not the linear one: the live path stays ~1 ms).
  if (options.stages == EstimateStages::kPca) {
    const Clock::time_point t0 = Clock::now();
    warnIfCrossing(untangleBody(impl, r, tuning, out), out);
    out.timings.pcaMs += msSince(t0);
  }
  if (options.stages != EstimateStages::kLinear)
    keepStage(impl, options, EstimateStages::kPca, out.mesh, out);
  return linear;
}

/**
 * Stage 2's solve kept (`refined`) on out.mesh, untangled, and given `backOffTo` held back
 * towards that body if the result crosses itself more; kCancelled when the caller cancelled.
 */
[[gnu::noinline]] Status finishStage2(const Estimator::Impl& impl, const Requests& r,
                                      const Tuning& tuning, Result<Refinement> refined,
                                      const Mesh* backOffTo, Estimate& out) {
  if (refined.isOk()) {
    if (refined.value().stop == RefineStop::kCancelled) return cancelled();
    out.mesh = std::move(refined.value().mesh);
    out.refineIterations = refined.value().iterations;
    out.refineStop = refined.value().stop;
    out.refineDisplacement = refined.value().displacement;
  } else {
    out.warnings.push_back("stage 2 could not refine the body: " + refined.status().message());
  }
  const bool untangled = untangleBody(impl, r, tuning, out);
  if (backOffTo && tuning.untangle && out.intersectingPairsAfter > 0)
    backOffFolds(impl, *backOffTo, out);
  warnIfCrossing(untangled || out.refinementShare < 1, out);
  return Status();
}

/**
 * Fallback 1's targets: every request of `first` without the geodesics it left outside their
 * allowance (fixed vertex paths: the ones that run out of ways to change) or, with none of
 * those, without every request it left outside.
 */
std::vector<RefineTarget> withoutUnmet(const Estimator::Impl& impl, const Refinement& first) {
  const auto& defs = impl.model.definitions().measurements;
  auto unmet = [&](const RefinedMeasurement& m) {
    return !impl.withinAllowance(m.measurement, m.error);
  };
  auto geodesic = [&](const RefinedMeasurement& m) {
    return defs[m.measurement].kind == MeasurementKind::kGeodesic;
  };
  bool geodesicUnmet = false;
  for (const RefinedMeasurement& m : first.requested) geodesicUnmet |= unmet(m) && geodesic(m);
  std::vector<RefineTarget> kept;
  for (const RefinedMeasurement& m : first.requested)
    if (!unmet(m) || (geodesicUnmet && !geodesic(m))) kept.push_back({m.measurement, m.target});
  return kept;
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
    if (!impl.withinAllowance(r.given[j], error)) {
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

namespace {
Result<Estimate> estimatePasses(const Estimator::Impl& impl, const MeasurementValues& measurements,
                                const EstimateOptions& options, const Tuning& tuning);
}  // namespace

Result<Estimate> Estimator::estimate(const MeasurementValues& measurements,
                                     const EstimateOptions& options) const {
  return estimate(measurements, options, Tuning());
}

/**
 * The passes of an estimate and its three fallbacks, each run only when the one before leaves
 * its problem. A request is met when it is within its allowance (Impl::withinAllowance, the one
 * test); every pass's time and iterations count, whichever body is kept.
 *  1. retryWithoutUnmet: when stage 2 leaves requests unmet, it is solved again without them
 *     (withoutUnmet) and that is kept unless it meets fewer. Measurements that cannot all be
 *     met together (a kinked geodesic that has run out of straightening, or ANSUR's sleeve
 *     outseam shorter than the two arm segments it spans) make the constrained solve spread the
 *     misfit over their neighbours. At equal counts the retry wins: the first solve's partial
 *     progress on an unmet geodesic is bought with a spike (measured: a 25 mm bump at the elbow
 *     straightening the arm path, against ≤ 2 mm without it) and meets nothing more.
 *  2. retryCrossingsFromMean: a full estimate whose body still passes through itself after
 *     untangling is run again with stage 1's prior anchored at the model's mean, and that body
 *     is kept if it crosses itself less and meets as many requests.
 *  3. backOffFolds: when the kept body still crosses itself more than its linear body, its pass
 *     is run again with the refinement held back (backOffFolds): a valid body comes before
 *     meeting every request, and the ones then missed get their warnings.
 */
Result<Estimate> Estimator::estimate(const MeasurementValues& measurements,
                                     const EstimateOptions& options, const Tuning& tuning) const {
  BODYFIT_ASSIGN_OR_RETURN(Estimate out, estimatePasses(*impl_, measurements, options, tuning));
  if (const Rig* rig = impl_->model.rig()) out.joints = regressJoints(*rig, out.mesh.positions);
  return out;
}

namespace {

Result<Estimate> estimatePasses(const Estimator::Impl& impl, const MeasurementValues& measurements,
                                const EstimateOptions& options, const Tuning& tuning) {
  const Clock::time_point start = Clock::now();
  BODYFIT_ASSIGN_OR_RETURN(const Requests r, readRequests(impl.model, measurements));
  std::vector<RefineTarget> targets;
  for (std::size_t j = 0; j < r.given.size(); ++j) targets.push_back({r.given[j], r.targets[j]});
  const bool full = options.stages == EstimateStages::kFull;

  // One pass of the stages, stage 1 as `t` has it, within `budgetMs` from its start (0: none);
  // with `backOff` stage 2 may be held back towards the linear body.
  auto pass = [&](const Tuning& t, bool backOff, double budgetMs) -> Result<Estimate> {
    const Clock::time_point passStart = Clock::now();
    Estimate out;
    Mesh linearBody;
    BODYFIT_ASSIGN_OR_RETURN(const Conditional linear,
                             runLinearAndStage1(impl, r, options, t, backOff, linearBody, out));
    if (full) {
      const Clock::time_point t0 = Clock::now();
      const bool prepared = impl.refinerReady();
      BODYFIT_ASSIGN_OR_RETURN(const Refiner* refiner, impl.refiner());
      if (!prepared) out.timings.prepareMs = msSince(t0);
      RefineOptions ro;
      ro.maxOuterIterations = t.refineIterations;
      if (options.progress) ro.cancel = [&] { return !options.progress("full", 0.5); };
      auto solve = [&](const std::vector<RefineTarget>& these) {
        if (budgetMs > 0) ro.timeBudgetMs = std::max(1.0, budgetMs - msSince(passStart));
        return refiner->refine(out.mesh, these, ro);
      };
      auto met = [&](const Refinement& x) {  // over every request, the dropped ones included
        int n = 0;
        for (const RefineTarget& g : targets)
          n += impl.withinAllowance(g.measurement, x.values[g.measurement] - g.value);
        return n;
      };
      Result<Refinement> refined = solve(targets);
      // Fallback 1.
      if (t.retryWithoutUnmet && refined.isOk() && refined.value().stop != RefineStop::kCancelled &&
          !refined.value().allWithinTolerance && targets.size() > 1) {
        const std::vector<RefineTarget> fewer = withoutUnmet(impl, refined.value());
        if (!fewer.empty() && fewer.size() < targets.size()) {
          auto second = solve(fewer);
          if (second.isOk() && second.value().stop != RefineStop::kCancelled &&
              met(second.value()) >= met(refined.value())) {
            second.value().iterations += refined.value().iterations;
            refined = std::move(second);
          }
        }
      }
      BODYFIT_RETURN_IF_ERROR(
          finishStage2(impl, r, t, std::move(refined), backOff ? &linearBody : nullptr, out));
      out.timings.fullMs = msSince(t0) - out.timings.prepareMs;
      if (!keepGoing(options, "full", 1)) return cancelled();
      keepStage(impl, options, EstimateStages::kFull, out.mesh, out);
    }
    BODYFIT_RETURN_IF_ERROR(reportAchieved(impl, r, linear, out));
    return out;
  };
  auto met = [&](const Estimate& e) {
    int n = 0;
    for (const auto& [name, target] : e.requested)
      n += impl.withinAllowance(impl.model.measurementIndex(name), e.achieved.at(name) - target);
    return n;
  };

  BODYFIT_ASSIGN_OR_RETURN(Estimate kept, pass(tuning, false, options.timeBudgetMs));
  Tuning keptTuning = tuning;
  // Fallback 2.
  if (tuning.retryCrossingsFromMean && tuning.priorAtStart && full &&
      kept.intersectingPairsAfter > 0) {
    const std::optional<double> left = budgetLeft(options, start);
    if (!left) return kept;
    Tuning fromMean = tuning;
    fromMean.priorAtStart = false;
    auto retry = pass(fromMean, false, *left);
    if (!retry.isOk() && retry.status().code() == ErrorCode::kCancelled) return retry.status();
    if (retry.isOk()) {
      const bool better = retry.value().intersectingPairsAfter < kept.intersectingPairsAfter &&
                          met(retry.value()) >= met(kept);
      if (better) {
        std::swap(kept, retry.value());
        keptTuning = fromMean;
      }
      kept.retriedFromMean = better;
      addCost(retry.value(), kept);
    }
  }
  // Fallback 3.
  if (tuning.backOffFolds && tuning.untangle && full && kept.intersectingPairsAfter > 0) {
    const std::optional<double> left = budgetLeft(options, start);
    if (!left) return kept;
    auto held = pass(keptTuning, true, *left);
    if (!held.isOk() && held.status().code() == ErrorCode::kCancelled) return held.status();
    if (held.isOk()) {
      held.value().retriedFromMean = kept.retriedFromMean;
      addCost(kept, held.value());
      return held;
    }
  }
  return kept;
}

}  // namespace

}  // namespace bodyfit
