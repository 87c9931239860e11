// `bodyfit eval`: how well estimation (bodyfit/estimate.h) does, measured (docs/method.md §5, issue
// 5).
//
// Per model (one sex):
//   held-out  population bodies never trained on, all measurements given: |achieved − requested|
//             per measurement and stage, and the per-vertex distance to the true body (also with
//             few measurements given). The bodies are the model's recorded test split, rebuilt
//             with the population builder from the seed and size in the model's provenance (the
//             ids are checked against the recorded ones) or read from the population file
//             `bodyfit build-models` writes beside the model (slider values per body), or freshly
//             drawn bodies from the same builder with another seed.
//   ansur     real measurement vectors: ANSUR II subjects, every catalogue measurement ANSUR has:
//             the same fidelity table and the share of (subject, measurement) pairs within the
//             ISO 20685-1 allowance.
//   few       ANSUR II subjects with {stature, body_mass} and {stature, body_mass, chest, waist,
//             hip}: error of the predicted (conditional mean) and achieved omitted measurements
//             against the subject's own, next to ordinary least squares fitted on the other ANSUR
//             subjects (a disjoint split): the statistical floor.
//   timing    per-stage medians on one thread.
// Subjects are chosen deterministically (evenly spaced through the CSV); work is spread over
// threads by case and gathered in case order, so every figure but the timings is independent of
// the thread count.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "bodyfit/body_basis.h"
#include "bodyfit/estimate.h"
#include "bodyfit/measure.h"
#include "bodyfit/model.h"
#include "bodyfit/status.h"
#include "fit/tuning.h"

namespace bodyfit::eval {

// kAuto: kFile when the model's provenance names its population file (population.file, beside
// the model) and it exists, else kRebuild.
enum class HeldOutSource { kAuto, kFile, kRebuild, kFresh, kNone };

struct EvalOptions {
  std::string ansurDir;     // the two ANSUR II CSVs
  int ansurSubjects = 200;  // per sex, evaluated; the rest fit the least-squares baseline
  int threads = 2;          // estimates run in parallel
  HeldOutSource heldOut = HeldOutSource::kAuto;
  std::string populationFile;  // kFile: overrides the one the provenance names
  int freshBodies = 50;        // kFresh: bodies drawn
  uint64_t freshSeed = 7;      // kFresh: population seed (the models' is 20240613)
  int maxHeldOut = 0;          // > 0: evaluate at most this many held-out bodies (the first ones)
  int timingSubjects = 30;     // single-threaded timing pass on the first ANSUR subjects
  bool checkIntersections = true;
  EstimateOptions estimate;  // the estimates' options (stages are set per part)
  fit::Tuning tuning;        // how they are solved: the defaults, or alternatives to measure
  // For the held-out bodies (population builder): the basis, the measurement definitions and
  // the text of data/ansur2_stats.json the models were built with.
  const BodyBasis* basis = nullptr;
  MeasurementSet populationDefinitions;
  std::string ansurStatsJson;
  // Progress lines (stage, done, total); may be empty.
  void (*log)(const std::string& line) = nullptr;
};

struct ModelInput {
  std::string path;
  const ShapeModel* model = nullptr;
};

struct EvalReport {
  std::string markdown;
  std::string json;  // pretty-printed
};

// Evaluates every model. InvalidArgument on bad options or a model without a sex in its
// provenance; errors reading the ANSUR CSVs or building the population pass through.
Result<EvalReport> evaluate(const std::vector<ModelInput>& models, const EvalOptions& options);

// Ordinary least squares y ≈ a + bᵀx fitted on rows of (x, y): returns [a, b...]. For the
// baseline; exposed for tests.
std::vector<double> leastSquares(const std::vector<std::vector<double>>& x,
                                 const std::vector<double>& y);

}  // namespace bodyfit::eval
