// Learning the shape model from registered bodies (docs/method.md §2; Wuhrer & Shu 2013, §4):
//
//  1. Measure every body (Measurer, definition order) and split off a held-out test set
//     (deterministic from the seed; never trained on).
//  2. PCA of the training bodies through their n×n Gram matrix (never a 3V×3V covariance): mean μ,
//     directions A = Xc U Λ^{-1/2} (re-orthonormalised, sign fixed so each column's largest entry
//     is positive, for stable bytes), variances σ_k² = λ_k / (n − 1).
//  3. K: held-out reconstruction error per K = 1..Kmax (mean and max per-vertex distance, mm, of
//     μ + A_K A_Kᵀ (X − μ) to X, with the basis as stored). Unless fixed by the caller, K is the
//     smallest K whose mean error is within kToleranceMm of the error at Kmax (and, when
//     kTargetMeanMm > 0, the smallest K whose mean error is at most that instead, else Kmax).
//  4. W = Aᵀ (X − μ); joint mean and covariance (1 / (n − 1)) of (W, P) over the training bodies.
//  5. Regression W = B·[P; 1]: P standardised with the training mean and SD, ridge λ on the
//     standardised coefficients (intercept not penalised):
//        C = Σ_WZ (Σ_ZZ + λ I)⁻¹,  B_P = C diag(1 / sd),  b_0 = mean(W) − B_P mean(P),
//     λ from ridgeGrid by k-fold cross-validation on the training split (criterion: RMS
//     per-vertex error, mm, of the reconstructed bodies = |w − ŵ| / √V since A is orthonormal).
//     Conditioning the joint Gaussian on all M measurements with Σ_PP + λ diag(Σ_PP) gives the
//     same B, so the estimator can reproduce it from the stored covariance.
// Single-threaded and deterministic: the same inputs give the same model bytes.
#pragma once

#include <string>
#include <vector>

#include "bodyfit/measure.h"
#include "bodyfit/mesh.h"
#include "bodyfit/model.h"
#include "bodyfit/status.h"

namespace bodyfit {

struct TrainOptions {
  double testFraction = 0.1;  // held-out share, rounded; 0 = no held-out set (K then = Kmax)
  uint64_t seed = 1;          // the held-out split and the CV folds
  int maxComponents = 40;     // Kmax (clamped to n − 2 for n training bodies)
  int components = 0;         // > 0: use exactly this K (still reports every K up to it)
  double kToleranceMm = 0.1;  // K rule, see the file comment
  double kTargetMeanMm = 0;   // K rule, see the file comment (0 = off)
  std::vector<double> ridgeGrid = {0, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3, 1};
  int cvFolds = 5;
  double densityKgPerM3 = 0;  // > 0: sets every volume measurement's density before measuring
  BasisStorage basisStorage =
      BasisStorage::kPacked;         // falls back to float32 if quantising costs > 0.1 mm
  std::vector<std::string> bodyIds;  // names of the bodies for the test split (default "0", "1"…)
  // Subsets of measurement names to evaluate the held-out conditional-Gaussian regression with
  // (reported only; e.g. {stature, body_mass, chest, waist, hip}).
  std::vector<std::vector<std::string>> evaluationSubsets;
  std::string provenanceJson = "{}";  // a JSON object; the trainer adds a "training" member
};

struct ReconstructionErrorRow {
  int components = 0;
  double cumulativeExplainedVariance = 0;
  double meanMm = 0;  // mean per-vertex distance over held-out bodies and vertices
  double maxMm = 0;   // largest per-vertex distance
};

struct RidgeCvRow {
  double lambda = 0;
  double rmsVertexMm = 0;  // k-fold CV, over training bodies
};

struct RegressionError {
  std::vector<std::string> measurements;  // the given subset (all M for the full regression)
  double meanMm = 0;  // per-vertex distance to the ground-truth body, mean over held-out bodies
  double maxMm = 0;   // worst vertex of any held-out body
  double worstBodyMeanMm = 0;
};

struct TrainingReport {
  int inputBodies = 0, trainingBodies = 0, testBodies = 0;
  int maxComponents = 0, components = 0;
  std::string componentRule;                                   // how K was chosen, in words
  std::vector<double> explainedVariance;                       // per component, up to Kmax
  std::vector<ReconstructionErrorRow> heldOutReconstruction;   // K = 1..Kmax (empty: no test set)
  std::vector<ReconstructionErrorRow> trainingReconstruction;  // K = 1..Kmax, training bodies
  int cvFolds = 0;
  std::vector<RidgeCvRow> ridgeCv;
  double ridgeLambda = 0;
  RegressionError heldOutRegression;            // all measurements, the stored B
  std::vector<RegressionError> heldOutSubsets;  // conditional Gaussian, options.evaluationSubsets
  bool quantised = false;
  BasisStorage basisStorage = BasisStorage::kFloat32;  // as stored
  double quantisationMaxErrorMm = 0;  // max vertex |int16 − float32 reconstruction|, every body
  double secondsMeasure = 0, secondsPca = 0, secondsSelect = 0, secondsRegression = 0;
  std::string toJson() const;  // pretty-printed
};

struct TrainedModel {
  ShapeModel model;
  TrainingReport report;
};

// InvalidArgument naming the body index when a body has another vertex count or other indices
// than the template or a non-finite coordinate; when there are too few training bodies
// (n ≥ K + 2); on bad options. Measurement errors (e.g. NoIntersection) name the body index.
Result<TrainedModel> trainShapeModel(const std::vector<Mesh>& bodies, const Mesh& templateMesh,
                                     const MeasurementSet& set, const TrainOptions& options);

}  // namespace bodyfit
