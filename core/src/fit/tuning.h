// How the estimator solves and which fallbacks it runs. Internal to the core: a caller of
// bodyfit/estimate.h chooses what to estimate (EstimateOptions), not how; these are fixed at the
// values docs/evaluation.md measured and chose. The evaluation tool and the tests set them to
// measure alternatives (the three-argument Estimator::estimate).
#pragma once

namespace bodyfit::fit {

struct Tuning {
  // Stage 1: iterations of its solver, and the weight γ of the prior Σ (w_k − a_k)²/σ_k² against
  // the measurement energy Σ ((m − target) / allowance)² (a: see priorAtStart). γ = 1, measured
  // (docs/evaluation.md): weaker lets stage 1 trade shape for the last fraction of a millimetre
  // (0.01: held-out vertex error 9.4 mm against 4.6); 3 cut the female held-out error from 5.57
  // to 5.34 mm but left more for stage 2 on ANSUR (98.5 % against 99.25 % of the pairs within
  // allowance, arm_length aside). Re-measured after arm_length's fix: 30 gives 5.27 mm (male
  // 4.27 against 4.22) at twice stage 2's displacement, and was slower in the benchmark.
  int pcaIterations = 40;
  double priorWeight = 1.0;
  // Stage 1 pulls the weights towards its start (true) or the model's mean.
  bool priorAtStart = true;
  // Stage 1 starts from the conditional mean given the requested values as noisy observations,
  // τ_i = observationNoise × allowance_i (0: the exact conditional, the linear stage's body).
  // 0.3 measured best among 0, 0.3, 1 (ANSUR fidelity and held-out vertex error).
  double observationNoise = 0.3;
  // Trust region on the PCA weights, as a Mahalanobis distance r = √(Σ w_k² / σ_k²) from the
  // model's mean (0: none). Linear prediction extrapolates without limit, and far outside the
  // training population (a 1.60 m waist) the PCA body stops being a body: necks collapse or
  // swallow the shoulders. A linear prediction beyond the bound is scaled back onto it, stage 1
  // is held inside it (a penalty), and stage 2, whose smooth per-vertex change is not tied to
  // the model's span, makes up the rest. Capping adds a warning; the requested values are never
  // changed.
  double maxMahalanobis = 25;
  // Stage 2's outer iterations (RefineOptions::maxOuterIterations): it stops at its tolerance;
  // docs/stage2.md: 3 leaves 1 in 3 cases short.
  int refineIterations = 8;
  // After the last stage (pca or full), push apart the body's sheets where it passes through
  // itself (breast into chest, the folds behind the armpits, the thighs); the head, hands and
  // feet are left out. False keeps the stage's body as it is, for comparison.
  bool untangle = true;

  // The fallbacks, each listed with its rule in Estimator::estimate (estimate.cpp).
  // Stage 2 solved again without the requests it left outside their allowance.
  bool retryWithoutUnmet = true;
  // A full estimate whose body still crosses itself run again with stage 1 anchored at the
  // model's mean. Anchored at the mean, stage 1 folds a body far less (eval: final held-out
  // female bodies with crossing pairs 0 against 5) but is further from the true body on average
  // (6.0 against 5.6 mm), so it is the fallback, not the default.
  bool retryCrossingsFromMean = true;
  // A full estimate whose body crosses itself more than its linear body has its refinement held
  // back (eval: 1 of 800 bodies).
  bool backOffFolds = true;
};

}  // namespace bodyfit::fit
