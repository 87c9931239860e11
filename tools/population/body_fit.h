// One population body's fit: the sliders that make a body with the drawn measurements, by bounded
// Levenberg–Marquardt (or L-BFGS-B, for comparison) on the measurement residuals and a prior.
// Private to tools/population.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "bodyfit/body_jacobian.h"
#include "bodyfit/measure.h"
#include "population/population.h"
#include "population/rng.h"

namespace bodyfit::population {

// What the fit needs about the measurements it matches.
struct Targets {
  std::vector<int> measurerIndex;  // per fitted measurement
  std::vector<double> sd;
  std::vector<double> scale;  // value multiplier (body_mass: ρ / ρ of the definitions)
};

struct FitOutcome {
  bool ok = false;  // a solution was computed (not: accepted)
  Eigen::VectorXd theta;
  FitStats stats;
};

struct FitContext {
  const BodyJacobian* jac;
  const Measurer* measurer;
  std::vector<double> base;    // every slider: defaults + fixed
  std::vector<uint32_t> free;  // slider indices
  std::vector<SliderSpec> specs;
  Eigen::VectorXd lo, hi;
  std::vector<std::vector<double>> kinks;  // per free slider
  const PopulationOptions* options;
  // Warm start: θ ≈ Bᵀ [standardised draw; 1], a ridge regression on the pilot's fits (empty:
  // start from the prior).
  Eigen::MatrixXd warm;
  Eigen::VectorXd priorWeight;  // per free slider
};

// The fit of one body: restarts from the warm start, the prior and perturbed priors until one
// meets every measurement within options->acceptSd; the best one otherwise.
FitOutcome fitOne(const FitContext& ctx, const Targets& targets, const Eigen::VectorXd& target,
                  const Eigen::VectorXd& prior, const Eigen::VectorXd& features, Rng& rng);

}  // namespace bodyfit::population
