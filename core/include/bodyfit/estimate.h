// Estimation: tape measurements in, a body out (METHOD.md §2–4, after Wuhrer & Shu 2013).
//   linear  condition the model's joint Gaussian of (PCA weights, measurements) on the given
//           subset: the body's weights, and the predicted mean ± SD of every measurement left out
//   pca     stage 1: L-BFGS on the PCA weights so the body meets the given measurements, with the
//           prior Σ w_k² / σ_k² keeping it human
//   full    stage 2: per-vertex refinement (bodyfit/refine.h) beyond what the model spans
// Only the measurements the caller gave are driven; predictions are reported, never forced.
#pragma once

#include <chrono>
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

enum class EstimateStages { kLinear, kPca, kFull };

// "linear", "pca", "full"; parseStages returns InvalidArgument for anything else.
const char* estimateStagesName(EstimateStages stages);
Result<EstimateStages> parseStages(const std::string& name);

// Name → value, mm (body_mass in kg).
using MeasurementValues = std::map<std::string, double>;

// Stage 1's solver on the PCA weights. Both minimise the same energy.
//   kGaussNewton (default): Levenberg–Marquardt on the K weights with the measurement Jacobian
//       Aᵀ∇m (the engine's gradients); each iteration one measurement with gradients and one
//       without. Few iterations: measured 5–10× faster than L-BFGS and lower energy (eval).
//   kLbfgs: LBFGSpp on the same energy (the paper's choice), for comparison.
enum class PcaSolver { kGaussNewton, kLbfgs };

struct EstimateOptions {
  EstimateStages stages = EstimateStages::kFull;
  // Stage 1: iterations of its solver, and the weight γ of the prior Σ (w_k − a_k)²/σ_k² against
  // the measurement energy Σ ((m − target) / allowance)² (a: see priorAtStart). γ = 1, measured
  // (docs/evaluation.md): weaker lets stage 1 trade shape for the last fraction of a millimetre
  // (0.01: held-out vertex error 9.4 mm against 4.6); 3 cut the female held-out error from 5.57
  // to 5.34 mm but left more for stage 2 on ANSUR (98.5 % against 99.25 % of the pairs within
  // allowance, arm_length aside). Re-measured after arm_length's fix: 30 gives 5.27 mm (male
  // 4.27 against 4.22) at twice stage 2's displacement, and was slower in the benchmark.
  int pcaIterations = 40;
  double priorWeight = 1.0;
  PcaSolver pcaSolver = PcaSolver::kGaussNewton;
  // Stage 1 (Gauss–Newton) pulls the weights towards its start (true) or the model's mean.
  bool priorAtStart = true;
  // Stage 1 starts from the conditional mean given the requested values as noisy observations,
  // τ_i = observationNoise × allowance_i (0: the exact conditional, the linear stage's body).
  // 0.3 measured best among 0, 0.3, 1 (ANSUR fidelity and held-out vertex error).
  double observationNoise = 0.3;
  // Stage 2 (see RefineOptions): outer iterations, and the paper's λ when usePaperEnergy.
  int refineIterations = 8;  // stops at tolerance; docs/stage2.md: 3 leaves 1 in 3 cases short
  bool usePaperEnergy = false;
  // When stage 2 leaves requests unmet, solve it once more without the unmet geodesics (or all
  // unmet requests) and keep that unless it meets fewer within their allowance (the unmet ones
  // are still reported).
  bool retryWithoutUnmet = true;
  double lambda = 0.1;
  // Stop early (the result is flagged not converged) when this much time has passed (0: none).
  double timeBudgetMs = 0;
  // Called between steps with the stage name and its progress in [0, 1]; return false to cancel
  // (the estimate then fails with ErrorCode::kCancelled).
  std::function<bool(const char* stage, double progress)> progress;
  // Trust region on the PCA weights, as a Mahalanobis distance r = √(Σ w_k² / σ_k²) from the
  // model's mean (0: none). Linear prediction extrapolates without limit, and far outside the
  // training population (a 1.60 m waist) the PCA body stops being a body: necks collapse or
  // swallow the shoulders. A linear prediction beyond the bound is scaled back onto it, stage 1
  // is held inside it (a penalty), and stage 2, whose smooth per-vertex change is not tied to
  // the model's span, makes up the rest. Capping adds a warning; the requested values are never
  // changed.
  double maxMahalanobis = 25;
  // Keep the body of every stage run (Estimate::stageBodies), each measured: for evaluation.
  bool keepStages = false;
  // After the last stage (pca or full), push apart the body's sheets where it passes through
  // itself (breast into chest, the folds behind the armpits, the thighs); the head, hands and
  // feet are left out. False keeps the stage's body as it is, for comparison.
  bool untangle = true;
  // A full estimate whose body still passes through itself after untangling is run once more
  // with stage 1's prior pulling towards the model's mean (priorAtStart false), and that body is
  // kept if it crosses itself less and meets as many requests within their allowance. Anchored
  // at the mean, stage 1 folds a body far less (eval: final held-out female bodies with crossing
  // pairs 0 against 5) but is further from the true body on average (6.0 against 5.6 mm), so it
  // is the fallback, not the default. The retry's time and iterations add to the estimate's,
  // whether its body is kept or not.
  bool retryCrossingsFromMean = true;
  // When the full estimate's body (after the retry above) still crosses itself more than its
  // linear body, the refinement is held back: the body keeps the largest share of its change
  // from the linear body (bisection, 1/16 apart) whose untangled body crosses no more. A valid
  // body comes before meeting every request: the ones then missed get their warnings. Costs one
  // more pass, on such bodies only (eval: 1 of 800).
  bool backOffFolds = true;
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
  // Untangling (EstimateOptions::untangle): intersecting triangle pairs the last stage left, the
  // pairs still there afterwards (a warning names them), and the largest vertex move.
  std::size_t intersectingPairsBefore = 0, intersectingPairsAfter = 0;
  double untangleMoveMm = 0;
  // The body is the retry's (EstimateOptions::retryCrossingsFromMean).
  bool retriedFromMean = false;
  // Share of the change from the linear body (stages 1 and 2) that the body keeps: below 1 when
  // it was held back (EstimateOptions::backOffFolds).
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

  const ShapeModel& model() const;
  // The measurement engine of the model's template, shared with every estimate.
  const Measurer& measurer() const;

  struct Impl;

 private:
  explicit Estimator(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  // One pass of the stages (estimate adds the crossing retry on top); `backOff`: stage 2 may be
  // held back (EstimateOptions::backOffFolds).
  Result<Estimate> estimateOnce(const MeasurementValues& measurements,
                                const EstimateOptions& options, bool backOff = false) const;
  // `kept` as estimate returns it, or its pass run again with backOff when its body still
  // crosses itself (EstimateOptions::backOffFolds); `start`: when estimate began.
  Result<Estimate> backOffIfFolded(const MeasurementValues& measurements,
                                   const EstimateOptions& options,
                                   std::chrono::steady_clock::time_point start,
                                   Estimate kept) const;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace bodyfit
