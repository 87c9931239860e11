// Estimation from measurements (Wuhrer & Shu 2013, METHOD.md §2–4): conditional-Gaussian linear
// prediction, stage 1 on the PCA weights (fit/stage1.h), stage 2 per-vertex refinement, then
// untangling, the crossing retry and the back-off.
#include "bodyfit/estimate.h"

#include <cmath>
#include <optional>
#include <sstream>

#include "fit/estimator_impl.h"
#include "fit/stage1.h"

namespace bodyfit {

using Eigen::VectorXd;

using fit::Clock;
using fit::mahalanobis;
using fit::msSince;
using fit::Requests;

namespace {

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
  // The same pass again, now allowed to hold stage 2 back (towards that pass's linear body).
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
// 49 KB wasm function, and V8 compiles a function as a whole: its baseline compile took ~30 ms
// inside the first estimate (node, --trace-wasm-compilation-times), ~6 ms split.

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
  if (backOffTo && options.untangle && out.intersectingPairsAfter > 0)
    backOffFolds(impl, *backOffTo, out);
  warnIfCrossing(untangled || out.refinementShare < 1, out);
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
  const VectorXd start1 = fit::robustStart(impl, r, options, weights);
  const Mesh linearBody = backOff || options.keepStages ? model.reconstruct(weights) : Mesh{};
  if (options.keepStages) keepStage(EstimateStages::kLinear, linearBody);

  if (options.stages != EstimateStages::kLinear) {
    fit::runStage1(impl, r, options, start1, weights, out);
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
