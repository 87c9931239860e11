// Stage 1 (docs/method.md §4): from the linear prediction to PCA weights whose body meets the
// requested measurements, by Levenberg–Marquardt.
#pragma once

#include <Eigen/Core>

#include "fit/estimator_impl.h"

namespace bodyfit::fit {

/**
 * Stage 1's start: the conditional mean with the requested values taken as noisy observations
 * (Σ_SS + diag(τ²), τ = observationNoise × allowance). Real measurement vectors disagree with the
 * model's measurement manifold by more than its tiny ridge allows, and the exact conditional
 * then extrapolates along directions the population barely varies in. `weights` (the linear
 * prediction) without observation noise.
 */
Eigen::VectorXd robustStart(const Estimator::Impl& impl, const Requests& r, const Tuning& tuning,
                            const Eigen::VectorXd& weights);

/**
 * Stage 1 from `start`: `weights` become its result, left as they are when it fails; sets
 * out.pcaIterations and out.timings.pcaMs.
 */
void runStage1(const Estimator::Impl& impl, const Requests& r, const Tuning& tuning,
               const Eigen::VectorXd& start, Eigen::VectorXd& weights, Estimate& out);

}  // namespace bodyfit::fit
