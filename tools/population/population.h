// The training population: MakeHuman bodies whose measurements follow ANSUR II (issue 4,
// deliverables 2 and 3; method from docs/population.md §4).
//
// Per body: draw a measurement vector from the ANSUR multivariate normal of one sex (the catalogue
// measurements ANSUR has, body mass and age), then fit slider values θ by bounded least squares,
//   min_θ Σ_i ((m_i(θ) − target_i) / SD_i)² + Σ_k w_k² (θ_k − θ0_k)²,   lo ≤ θ ≤ hi,
// with the measurement Jacobian of body_jacobian.h (moving-cut girths). Solver: bounded
// Levenberg–Marquardt with the kinks of the mixing rules as breakpoints (L-BFGS-B from LBFGSpp on
// request, for comparison), warm-started from a ridge regression of the pilot's fits, then the
// prior, then perturbed priors while the worst residual stays above the acceptance threshold.
// θ0 is neutral (macros 0.5, modifiers 0) with the age slider at the subject's age (held 10×
// more firmly). Failed fits and self-intersecting bodies (self_intersection.h; the drop rule is
// PopulationOptions::contactDepthMm / dropFlipped) are counted and dropped; candidates are drawn
// until N bodies are kept, and each candidate depends only on (seed, sex, its index), so the
// result does not depend on the thread count.
//
// Head circumference is fitted with MakeHuman's head scale and fat sliders (without them only the
// macros reach the head: the default woman is −2.6 SD, and the population was −1.5 SD).
// Left out of the fit by default (PopulationOptions::unfitted), measured: arm_length. ANSUR's
// sleeve outseam differs from its own two segment lengths by −9 ± 8 mm from subject to subject;
// fitting all three would ask every body for that spread too (not tried). The tape's end is
// placed so that on average it is ANSUR's (find_landmarks.cpp, kSleeveShortfallMm), and the
// population's arm_length is what the fitted segments give.
//
// Body mass (deliverable 3): a pilot of candidates is fitted to every measurement except
// body_mass (volume is shape); the density minimising Σ (ρ·V_i − mass_i)² over the pilot is
// ρ = Σ V_i·mass_i / Σ V_i². The residual ρV − mass of that pilot is reported. With
// MassMode::kFit (default) the population bodies are then fitted with ρ·V as one more
// measurement (volume is a fitted quantity at the calibrated density); with kCalibrate body_mass
// is left out of the fit and is whatever ρ·V the shape gives (ρ then from the kept bodies).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "bodyfit/body_basis.h"
#include "bodyfit/measure.h"
#include "bodyfit/status.h"

namespace bodyfit::population {

// One sex of data/ansur2_stats.json.
struct AnsurStats {
  std::string sex;
  std::string attribution;
  std::vector<std::string> names;  // "variables" order: measurements, body_mass, age
  Eigen::VectorXd mean, sd;
  Eigen::MatrixXd covariance, correlation;
  int indexOf(const std::string& name) const;
};

// Parses the JSON text of data/ansur2_stats.json. ModelFormat naming what is missing or malformed;
// InvalidArgument for a sex the file does not have.
Result<AnsurStats> parseAnsurStats(const std::string& jsonText, const std::string& sex);

enum class Solver { kLevenbergMarquardt, kLbfgsb };
enum class MassMode { kCalibrate, kFit };

struct PopulationOptions {
  std::size_t n = 2000;  // bodies kept (candidates are drawn until there are n)
  uint64_t seed = 20240613;
  int threads = 2;
  Solver solver = Solver::kLevenbergMarquardt;
  MassMode mass = MassMode::kFit;
  std::size_t pilot = 150;    // shape-only fits: density (kFit) and the warm start
  double priorWeight = 0.02;  // w: pull of each slider towards θ0 (in SD per slider unit)
  double acceptSd = 0.05;     // a fit is accepted when max |residual| < this (SD units)
  int restarts = 3;           // extra starts for a fit that is not accepted
  // A dropped candidate (failed fit or self-intersecting) is replaced by up to this many redraws
  // near it (population.cpp kRedrawAlpha), so dropping does not bias the population's tails.
  int redraws = 3;
  int maxIterations = 60;  // solver iterations per start
  bool checkIntersections = true;
  // Drop bodies with flipped triangles too (normal > 90° from the template's). Off by default:
  // measured, they sit in deep creases (under the bust, under the belly, behind the armpit) of
  // most fitted women without any two surface parts crossing; they are counted either way.
  bool dropFlipped = false;
  // Left and right halves may overlap by up to 2 × this where they touch (thighs, the natal
  // cleft): skin in contact, which a mesh can only show as a shallow crossing. Deeper crossings,
  // any crossing of two parts on one side (breast into torso) and arms inside the body drop it.
  double contactDepthMm = 2.5;
  // A self-intersecting body is fitted once more with every modifier's range (and breast size's)
  // shrunk to this fraction around its prior; 0 (the default) turns the retry off. Measured at
  // 0.6: 51 of 55 retried women then missed their measurements (median 0.24 SD), so the retry
  // only turned drops into failed fits.
  double tighterRetry = 0;
  // Measurements drawn and reported but left out of the fit (and of its acceptance test).
  std::vector<std::string> unfitted = {"arm_length"};
  // Sliders fitted besides freeSliders(sex), bounded to [−1, 1] (modifiers).
  std::vector<std::string> extraSliders;
  // Bounds replacing freeSliders()' for the named sliders: name → (lo, hi).
  std::map<std::string, std::pair<double, double>> boundOverrides;
  // Called from worker threads as candidates finish (done, total so far); may be empty.
  std::function<void(std::size_t, std::size_t)> progress;
};

// Free sliders and their bounds for one sex (docs/population.md §4).
struct SliderSpec {
  std::string name;
  double lo = 0, hi = 1;
  double prior = 0;       // θ0 (age: per subject)
  double priorScale = 1;  // this slider's prior weight, in units of PopulationOptions::priorWeight
};
std::vector<SliderSpec> freeSliders(const std::string& sex);
// Sliders held fixed for one sex (gender), all others keep the basis default.
SliderValues fixedSliders(const std::string& sex);

struct FitStats {
  int iterations = 0;   // solver iterations over all starts
  int evaluations = 0;  // body builds + measurements with Jacobian
  int starts = 0;       // 1 + restarts used
  double maxResidualSd = 0;
  double rmsResidualSd = 0;
  double seconds = 0;      // wall time of this fit (not written to the file)
  bool tightened = false;  // refitted within tighter bounds after a self-intersection
};

struct PopulationBody {
  uint32_t index = 0;  // candidate index
  int redraw = 0;      // 0: the candidate's own draw; r: its r-th replacement
  uint64_t seed = 0;   // the candidate's own seed (draw and restarts)
  double ageYears = 0;
  std::vector<double> sliders;   // free slider values, freeSliders() order
  std::vector<double> target;    // sampled, measurementNames order
  std::vector<double> achieved;  // measured on basis.build(), body_mass at the density
  FitStats fit;
};

struct DensityCalibration {
  double densityKgPerM3 = 0;
  std::size_t bodies = 0;
  double meanResidualKg = 0, sdResidualKg = 0, maxAbsResidualKg = 0;  // ρV − mass
};

struct Population {
  std::string sex;
  uint64_t seed = 0;
  PopulationOptions options;
  std::vector<std::string> measurementNames;  // ANSUR measurements incl. body_mass (no age)
  std::vector<SliderSpec> sliders;            // free sliders (priors: neutral)
  SliderValues fixed;
  DensityCalibration density;
  std::vector<PopulationBody> bodies;  // kept, by candidate index
  // Counts over the candidates fitted for the population (the pilot not included).
  std::size_t candidates = 0, failedFits = 0, selfIntersecting = 0;
  std::vector<double> failedResidualsSd;  // max |residual| of each failed fit
  // Fitted candidates with at least one of each kind of problem (SelfIntersectionReport),
  // dropped or not; and kept bodies with flipped triangles (PopulationOptions::dropFlipped).
  std::size_t flippedBodies = 0, midlineBodies = 0, armInsideBodies = 0, intersectingBodies = 0;
  std::size_t keptWithFlips = 0;
  std::size_t keptRedraws = 0;                   // kept bodies that replace a dropped draw
  std::size_t tightened = 0, keptTightened = 0;  // retried within tighter bounds; kept of those
  std::size_t sameSideBodies = 0;                // with same-side triangle pairs (dropped)
  std::size_t cleftOnlyBodies = 0;      // with crossing pairs in the natal cleft only (kept)
  std::vector<double> midlineDepthsMm;  // of every fitted candidate whose halves cross
  // Timing (wall seconds; not written to the file, so the bytes stay deterministic).
  double fitSeconds = 0, checkSeconds = 0, totalSeconds = 0;
};

// Builds the population of `stats.sex`. InvalidArgument for bad options or a basis / measurement
// set that lacks a slider or an ANSUR measurement; OptimizationFailed when too few candidates
// can be fitted (fewer than n kept after 3n candidates).
Result<Population> buildPopulation(const BodyBasis& basis, const Measurer& measurer,
                                   const AnsurStats& stats, const PopulationOptions& options);

// Slider values of body `i`, for basis.build(): the fixed sliders plus the free ones.
SliderValues bodySliders(const Population& population, std::size_t i);

// The population file: compact JSON, names listed once, per body its candidate index, seed,
// age, slider values, sampled target and achieved measurements. Fixed key order and rounding
// (sliders 1e-6, measurements 0.01 mm / 0.001 kg; achieved values are measured on the bodies the
// rounded sliders build): the same inputs give the same bytes.
std::string toJson(const Population& population);

// Population vs ANSUR, per measurement.
struct ComparisonRow {
  std::string name;
  double ansurMean = 0, ansurSd = 0, mean = 0, sd = 0;
  double meanOffsetSd = 0;      // (mean − ansurMean) / ansurSd
  double sdRatio = 0;           // sd / ansurSd
  double worstCorrelation = 0;  // max over partners |r − r_ANSUR|
  std::string worstPartner;
};
struct Comparison {
  std::vector<ComparisonRow> rows;
  double worstMeanOffsetSd = 0, worstSdRatioError = 0, worstCorrelation = 0;
  std::string worstPair;
  bool withinTargets() const;  // 0.1 SD, 10 %, 0.1 (issue 4)
};
// `targets`: compare the sampled targets of the kept bodies instead of what they achieved (the
// part of the difference that is sampling and dropping, not fitting).
Comparison compare(const Population& population, const AnsurStats& stats, bool targets = false);
// A fixed-width text table of the comparison.
std::string formatComparison(const Comparison& comparison);

}  // namespace bodyfit::population
