// Estimation: tape measurements in, a body out (METHOD.md §2–4, after Wuhrer & Shu 2013).
//   linear  condition the model's joint Gaussian of (PCA weights, measurements) on the given
//           subset: the body's weights, and the predicted mean ± SD of every measurement left out
//   pca     stage 1: L-BFGS on the PCA weights so the body meets the given measurements, with the
//           prior Σ w_k² / σ_k² keeping it human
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
#include "bodyfit/status.h"

namespace bodyfit {

enum class EstimateStages { kLinear, kPca, kFull };

// "linear", "pca", "full"; parseStages returns InvalidArgument for anything else.
const char* estimateStagesName(EstimateStages stages);
Result<EstimateStages> parseStages(const std::string& name);

// Name → value, mm (body_mass in kg).
using MeasurementValues = std::map<std::string, double>;

// The documented plausible range of a measurement: ANSUR II's extremes over both sexes widened
// to 0.7 × min and 1.35 × max (so a 2.10 m stature or a 1.60 m waist is accepted, a 3 m stature
// is not). Values outside are MeasurementOutOfRange, never clamped.
struct PlausibleRange {
  double min = 0, max = 0;
};
Result<PlausibleRange> plausibleRange(const std::string& measurement);

struct EstimateOptions {
  EstimateStages stages = EstimateStages::kFull;
  // Stage 1: L-BFGS iterations, and the weight of the prior Σ w_k²/σ_k² against the measurement
  // energy Σ ((m − target) / allowance)².
  int pcaIterations = 40;
  double priorWeight = 1e-2;
  // Stage 2 (see RefineOptions): outer iterations, and the paper's λ when usePaperEnergy.
  int refineIterations = 8;  // stops at tolerance; docs/stage2.md: 3 leaves 1 in 3 cases short
  bool usePaperEnergy = false;
  double lambda = 0.1;
  // Stop early (the result is flagged not converged) when this much time has passed (0: none).
  double timeBudgetMs = 0;
  // Called between steps with the stage name and its progress in [0, 1]; return false to cancel
  // (the estimate then fails with ErrorCode::kCancelled).
  std::function<bool(const char* stage, double progress)> progress;
};

struct Prediction {
  double mean = 0;
  double sd = 0;
};

struct StageTiming {
  double linearMs = 0, pcaMs = 0, fullMs = 0, measureMs = 0;
};

struct Estimate {
  Mesh mesh;
  MeasurementValues requested;
  MeasurementValues achieved;                   // every measurement, measured on `mesh`
  std::map<std::string, Prediction> predicted;  // measurements not given: conditional mean ± SD
  StageTiming timings;
  int pcaIterations = 0;
  int refineIterations = 0;
  bool converged = false;  // every requested measurement within its ISO 20685-1 allowance
  // Plain words, one per requested measurement that could not be met (and other notes).
  std::vector<std::string> warnings;
};

// Holds what every estimate with one model reuses: the measurement engine and the factored
// smoothness prior of stage 2. Create once per model (tens of ms), then estimate many times;
// immutable and thread-safe.
class Estimator {
 public:
  static Result<Estimator> create(const ShapeModel& model);

  // InvalidArgument for an empty set or an unknown name (the message lists the valid names);
  // MeasurementOutOfRange for a value that is not finite or outside its plausible range (the
  // message names the measurement and the range); Cancelled when progress() asked to stop.
  Result<Estimate> estimate(const MeasurementValues& measurements,
                            const EstimateOptions& options = {}) const;

  const ShapeModel& model() const;

  struct Impl;

 private:
  explicit Estimator(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const Impl> impl_;
};

}  // namespace bodyfit
