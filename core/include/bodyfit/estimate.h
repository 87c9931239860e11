// Estimation: tape measurements in, a body out (docs/method.md §2–4, after Wuhrer & Shu 2013).
//   linear  condition the model's joint Gaussian of (PCA weights, measurements) on the given
//           subset: the body's weights, and the predicted mean ± SD of every measurement left out
//   pca     stage 1: Levenberg–Marquardt on the PCA weights so the body meets the given
//           measurements, with the prior Σ w_k² / σ_k² keeping it human
//   full    stage 2: per-vertex refinement (bodyfit/refine.h) beyond what the model spans
// Only the measurements the caller gave are driven; predictions are reported, never forced.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bodyfit/mesh.h"
#include "bodyfit/model.h"
#include "bodyfit/refine.h"
#include "bodyfit/status.h"

namespace bodyfit {

namespace fit {
struct Tuning;  // core/src/fit/tuning.h
}  // namespace fit

enum class EstimateStages { kLinear, kPca, kFull };

// "linear", "pca", "full"; parseStages returns InvalidArgument for anything else.
const char* estimateStagesName(EstimateStages stages);
Result<EstimateStages> parseStages(const std::string& name);

// Name → value, mm (body_mass in kg).
using MeasurementValues = std::map<std::string, double>;

// What a caller chooses. How the stages are solved and which fallbacks run is fixed (the
// internal core/src/fit/tuning.h, at the values docs/evaluation.md measured).
struct EstimateOptions {
  EstimateStages stages = EstimateStages::kFull;
  // Stop early (the result is flagged not converged) when this much time has passed (0: none).
  double timeBudgetMs = 0;
  // Called between steps with the stage name and its progress in [0, 1]; return false to cancel
  // (the estimate then fails with ErrorCode::kCancelled).
  std::function<bool(const char* stage, double progress)> progress;
  // Keep the body of every stage run (Estimate::stageBodies), each measured: for evaluation.
  bool keepStages = false;
};

struct Prediction {
  double mean = 0;
  double sd = 0;
};

// The body after one stage and every measurement on it (definition order), when
// EstimateOptions::keepStages.
struct StageBody {
  EstimateStages stage = EstimateStages::kLinear;
  Mesh mesh;
  std::vector<double> values;
};

struct StageTiming {
  double linearMs = 0, pcaMs = 0, fullMs = 0, measureMs = 0;
  // One-time work of an Estimator, done by its first full estimate and not counted in fullMs:
  // factoring stage 2's smoothness prior. 0 on every later estimate.
  double prepareMs = 0;
};

struct Estimate {
  Mesh mesh;
  // The skeleton's joints on `mesh` (bodyfit/rig.h: x, y, z per bone of model.rig(), mm); empty
  // when the model has no rig.
  std::vector<float> joints;
  MeasurementValues requested;
  MeasurementValues achieved;                   // every measurement, measured on `mesh`
  std::map<std::string, Prediction> predicted;  // measurements not given: conditional mean ± SD
  StageTiming timings;
  // √(Σ w_k² / σ_k²) of the linear prediction (before any cap) and of the final PCA weights.
  double linearMahalanobis = 0;
  double pcaMahalanobis = 0;
  int pcaIterations = 0;
  int refineIterations = 0;
  bool converged = false;  // every requested measurement within its ISO 20685-1 allowance
  // Plain words, one per requested measurement that could not be met (and other notes).
  std::vector<std::string> warnings;
  // Stage 2 only: why it stopped, and how far and how smoothly it moved the stage-1 body (as
  // solved, before any back-off: see refinementShare).
  RefineStop refineStop = RefineStop::kConverged;
  DisplacementStats refineDisplacement;
  // Untangling (after the last stage, pca or full: the body's sheets pushed apart where it passes
  // through itself): intersecting triangle pairs the last stage left, the pairs still there
  // afterwards (a warning names them), and the largest vertex move.
  std::size_t intersectingPairsBefore = 0, intersectingPairsAfter = 0;
  double untangleMoveMm = 0;
  // The body is the retry's: a full estimate whose body still crossed itself was run again with
  // stage 1 anchored at the model's mean, and that body crosses itself less.
  bool retriedFromMean = false;
  // Share of the change from the linear body (stages 1 and 2) that the body keeps: below 1 when
  // it was held back because all of it folded the surface more than the linear body.
  double refinementShare = 1;
  // With EstimateOptions::keepStages: linear, then pca and full as far as they ran.
  std::vector<StageBody> stageBodies;
};

// Holds what every estimate with one model reuses: the measurement engine and the factored
// smoothness prior of stage 2. Create once per model (~2 ms natively), then estimate many
// times; thread-safe. What only stages 1 and 2 need is built by the first estimate that runs
// them (the prior, ~250 ms natively, by the first full one), so a linear estimate never waits
// for it.
class Estimator {
 public:
  static Result<Estimator> create(const ShapeModel& model);
  // The same, keeping `model` itself instead of a copy (a model is ~24 MB in memory).
  static Result<Estimator> create(ShapeModel&& model);

  // InvalidArgument for an empty set or an unknown name (the message lists the valid names);
  // MeasurementOutOfRange for a value that is not finite or outside its plausible range (the
  // message names the measurement and the range); Cancelled when progress() asked to stop.
  Result<Estimate> estimate(const MeasurementValues& measurements,
                            const EstimateOptions& options = {}) const;
  // The same with other solver settings (core/src/fit/tuning.h, internal): for the evaluation
  // tool and the tests.
  Result<Estimate> estimate(const MeasurementValues& measurements, const EstimateOptions& options,
                            const fit::Tuning& tuning) const;

  const ShapeModel& model() const;
  // The measurement engine of the model's template, shared with every estimate.
  const Measurer& measurer() const;

  struct Impl;

 private:
  explicit Estimator(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const Impl> impl_;
};

}  // namespace bodyfit
