// The statistical shape model (docs/method.md §2, after Wuhrer & Shu 2013): a PCA of registered
// bodies, the joint Gaussian of (PCA weights W, measurements P) and the full-set regression W =
// B·[P; 1].
//
//   X = A w + μ            reconstruct()        A: 3V×K, orthonormal columns; μ: 3V (mm)
//   w = Aᵀ (X − μ)         project()
//   w = B · [P; 1]         regress()            B: K × (M + 1), ridge λ on standardised P
//
// The joint mean / covariance of z = (W, P) (K + M) is what conditioning on any subset of the
// measurements needs. With the ridge used here, conditioning on all M measurements with
// Σ_PP + λ·diag(Σ_PP) in place of Σ_PP reproduces B exactly (train.cpp).
//
// File format (little-endian, version kShapeModelVersion; docs/model-format.md), loaded from bytes
// (the core does no I/O):
//   0   char[8]  magic "BFMODEL\0"
//   8   uint32   format version
//   12  uint32   header length H
//   16  H bytes  JSON header (UTF-8), then zero padding to a multiple of 4
//   ..  uint32   FNV-1a 32 of every byte before it (the header checksum: a prefix of the file can
//                be trusted before the rest has arrived)
//   D   arrays   at D + offset for each entry of header "arrays" (offsets multiples of 4, in table
//                order, contiguous up to 4-byte padding), each with its own FNV-1a 32 ("fnv1a32")
//   ..  uint32   FNV-1a 32 checksum (fnv1a32) of every byte before it
// Header fields: format, units ("mm"), template {vertices, triangles}, components (K),
// training_bodies (N), density_kg_m3, explained_variance [K], measurement_names [M], definitions
// (MeasurementSet::toJson as an object: landmarks and measurements), regression {ridge_lambda,
// standardised}, test_split {indices, ids}, provenance (object), packing (packed storage only:
// {mean_step_mm, basis_step_mm_per_sd}), arrays [{name, dtype, shape, offset, bytes, fnv1a32,
// and for an encoded array encoding {codec: "meshopt-vertex-0", stride} or, for the basis,
// chunks [{components, bytes}]}]. dtypes: "f32", "f64", "u32", "i16", "i32". Arrays, in this order
// (small and needed first, the basis last and leading components first, so that a prefix of the
// file already gives a linear body):
//   faces            u32 [T, 3]   (packed: vertex codec, one triangle per 12-byte vertex)
//   mean             f32 [V, 3]   (packed: i32 [V, 3], μ = value · mean_step_mm, vertex codec)
//   variances        f64 [K]      σ_k² of the training weights
//   joint_mean       f64 [K + M]
//   joint_covariance f64 [K + M, K + M]  (row-major)
//   regression       f64 [K, M + 1]      (row-major; last column is the intercept)
//   basis_scale      f32 [K]      (int16 and packed): A_jk = basis[k][j] · basis_scale[k]
//   basis            f32 [K, 3V] (column k of A is row k), or i16 [K, 3V]; packed: i16 in chunks
//                    of consecutive components, each chunk the vertex codec's encoding of V
//                    vertices holding the chunk's components' (x, y, z) values, zero-padded to a
//                    multiple of 4 bytes
// Optional (bodyfit/rig.h), present iff the header has "rig" {version, bones [J names], parents
// [J], taps K}; a file without them loads as before, one with a rig version this build does not
// know is ModelVersion:
//   rig_tap_vertices u32 [J, K]
//   rig_tap_weights  f32 [J, K]
//   rig_skin_joints  u8  [V, 4]
//   rig_skin_weights u8  [V, 4]
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bodyfit/measure.h"
#include "bodyfit/mesh.h"
#include "bodyfit/rig.h"
#include "bodyfit/status.h"

namespace bodyfit {

inline constexpr uint32_t kShapeModelVersion = 2;

// How many population SDs either side of the mean a measurement may lie when its definition
// states no plausible range (ShapeModel::plausibleRange); the web page's sliders span the same.
inline constexpr double kPlausibleRangeSd = 4;

// How the principal directions are stored. kInt16 quantises each column to int16 with its own
// scale (max |a| / 32767): half the bytes of float32; its reconstruction effect is measured by the
// trainer (TrainingReport::quantisationMaxErrorMm) and kept ≤ 0.1 mm. kPacked quantises each
// column for its own amplitude — one step in mm per standard deviation of its weight for all
// (Parts::packedStepMm), so every component adds the same error over ±3 SD and a small one needs
// few levels — and the mean to Parts::kPackedMeanStepMm, and entropy-codes them, and the faces,
// with meshoptimizer's vertex codec along a depth-first order of the template's vertices, the
// basis after a mesh prediction (core/src/model/basis_predictor.h, bodyfit/vertex_codec.h).
enum class BasisStorage { kFloat32, kInt16, kPacked };
// kPacked's default basis step (mm per SD: the coarsest round step whose reconstruction error
// stays within the budget tests/core/packed_model_test.cpp checks) and its mean's step (a power
// of two, so μ is exact in float32 and double alike).
inline constexpr double kDefaultPackedStepMm = 0.005;
inline constexpr double kPackedMeanStepMm = 1.0 / 1024;

class ShapeModel {
 public:
  // Everything a model holds. fromParts checks it and stores the basis in `basisStorage` form; the
  // model then holds exactly what its bytes hold (mean rounded to float32, basis to its storage),
  // so toBytes ∘ fromBytes is the identity and a trained model behaves as its loaded file does.
  struct Parts {
    uint32_t vertexCount = 0;
    std::vector<uint32_t> faces;  // 3 per triangle (the template's)
    MeasurementSet definitions;   // M = definitions.measurements.size(), in this order
    Eigen::VectorXd mean;         // μ, 3V, mm
    Eigen::MatrixXd basis;        // A, 3V × K
    BasisStorage basisStorage = BasisStorage::kInt16;
    Eigen::VectorXd variances;          // σ_k², K
    Eigen::VectorXd explainedVariance;  // fraction of the total training variance, K
    Eigen::VectorXd jointMean;          // K + M: (W, P)
    Eigen::MatrixXd jointCovariance;    // (K + M)², sample covariance (1 / (N − 1))
    Eigen::MatrixXd regression;         // B, K × (M + 1)
    double ridgeLambda = 0;             // on standardised measurements (train.h)
    double densityKgPerM3 = 0;          // of body_mass (also in the volume definitions)
    uint32_t trainingBodies = 0;        // N
    std::vector<uint32_t> testIndices;  // held-out bodies: indices into the trainer's input
    std::vector<std::string> testIds;   // and their names (same length)
    std::string provenanceJson = "{}";  // a JSON object: sources, licences, seeds, tool version
    // kPacked: the basis step in mm per SD of each weight (its error over ±3 SD, 1,000 random
    // weight vectors, is tested ≤ 0.1 mm: tests/core/packed_model_test.cpp).
    double packedStepMm = kDefaultPackedStepMm;
    std::optional<Rig> rig;  // skeleton, joint regressor, skin weights (optional)
  };

  // InvalidArgument naming the first inconsistency: sizes that disagree with V / K / M, face
  // indices out of range, non-finite values, negative variances, provenance not a JSON object.
  static Result<ShapeModel> fromParts(Parts parts);

  // Parses toBytes() output. ModelFormat naming what is wrong (truncated, wrong magic, checksum
  // mismatch, header JSON, a missing or mistyped field, an unknown dtype or array, an array whose
  // shape disagrees with V / K / M, a non-finite value naming its array); ModelVersion for another
  // format version. Never reads outside [data, data + size).
  static Result<ShapeModel> fromBytes(const uint8_t* data, std::size_t size);
  // The model a prefix of a packed file holds (the first `size` bytes of a download still
  // arriving; a whole file gives the whole model): the mean, the statistics and the leading
  // components whose chunks have arrived, each chunk checked by its own checksum. Its linear
  // bodies are the full model's without the missing components — the file orders them by
  // variance, and conditioning the leading weights of a Gaussian on measurements is the marginal
  // of conditioning all of them — so the rest only refines them. ModelFormat "incomplete" until
  // the header, the small arrays and one chunk are in; otherwise fromBytes' errors.
  struct Prefix;
  static Result<Prefix> fromPrefix(const uint8_t* data, std::size_t size);
  // Deterministic: the same model gives the same bytes. A kPacked model needs the vertex encoder:
  // where there is none (the wasm build) it is written as kInt16.
  std::vector<uint8_t> toBytes() const;
  // The same model with its basis (and, packed, its mean) stored as `storage`: what
  // `bodyfit pack-model` writes. InvalidArgument for a step that is not finite and positive.
  Result<ShapeModel> withBasisStorage(BasisStorage storage,
                                      double packedStepMm = kDefaultPackedStepMm) const;

  std::size_t vertexCount() const { return parts_.vertexCount; }
  std::size_t triangleCount() const { return parts_.faces.size() / 3; }
  std::size_t components() const { return static_cast<std::size_t>(parts_.basis.cols()); }
  std::size_t measurementCount() const { return parts_.definitions.measurements.size(); }
  const std::vector<uint32_t>& faces() const { return parts_.faces; }
  const MeasurementSet& definitions() const { return parts_.definitions; }
  std::vector<std::string> measurementNames() const;
  // Index of a measurement by name, or −1.
  int measurementIndex(const std::string& name) const;
  // The values an estimate accepts for measurement `index` (inclusive; others are
  // MeasurementOutOfRange, never clamped): the range its definition states, else the training
  // population's mean ± kPlausibleRangeSd SD (the joint mean and covariance), floored at 0. So a
  // model trained on a new measurement estimates it. Precondition: index < measurementCount().
  PlausibleRange plausibleRange(std::size_t index) const;
  const Eigen::VectorXd& mean() const { return parts_.mean; }
  const Eigen::MatrixXd& basis() const { return parts_.basis; }
  BasisStorage basisStorage() const { return parts_.basisStorage; }
  double packedStepMm() const { return parts_.packedStepMm; }
  const Eigen::VectorXd& variances() const { return parts_.variances; }
  const Eigen::VectorXd& explainedVariance() const { return parts_.explainedVariance; }
  const Eigen::VectorXd& jointMean() const { return parts_.jointMean; }
  const Eigen::MatrixXd& jointCovariance() const { return parts_.jointCovariance; }
  const Eigen::MatrixXd& regression() const { return parts_.regression; }
  double ridgeLambda() const { return parts_.ridgeLambda; }
  double densityKgPerM3() const { return parts_.densityKgPerM3; }
  std::size_t trainingBodies() const { return parts_.trainingBodies; }
  const std::vector<uint32_t>& testIndices() const { return parts_.testIndices; }
  const std::vector<std::string>& testIds() const { return parts_.testIds; }
  // Compact JSON text of the provenance object.
  const std::string& provenanceJson() const { return parts_.provenanceJson; }
  // The rig, or null for a model without one.
  const Rig* rig() const { return parts_.rig ? &*parts_.rig : nullptr; }
  // The same model with `rig` added or replaced (InvalidArgument when it does not fit V).
  Result<ShapeModel> withRig(Rig rig) const;

  // The mean body μ with the template's faces (a valid template for Measurer::create).
  Mesh meanMesh() const;
  // X = A w + μ. Precondition: weights.size() == components() (asserted; in release builds
  // missing weights count as 0 and extra ones are ignored).
  Mesh reconstruct(const Eigen::VectorXd& weights) const;
  // w = Aᵀ (X − μ). Precondition: body.vertexCount() == vertexCount() (asserted; in release builds
  // another size gives zero weights).
  Eigen::VectorXd project(const Mesh& body) const;
  // w = B · [P; 1], P in definition order (mm, kg for body_mass). Precondition:
  // measurements.size() == measurementCount() (asserted; zero weights otherwise).
  Eigen::VectorXd regress(const Eigen::VectorXd& measurements) const;

 private:
  ShapeModel() = default;
  Parts parts_;
  // kInt16: the per-column scales of the stored basis. The int16 values themselves are not kept:
  // basis / scale gives them back exactly (an int16 times a float is exact in double), so
  // toBytes re-derives them (quantisedBasis) and a loaded model holds 3 MB less.
  std::vector<float> basisScale_;

  // Shared by fromParts and fromBytes (shape_model.cpp): the consistency checks, as a message
  // (empty when consistent); the basis from its stored form (K × 3V little-endian int16, column
  // k contiguous, any alignment: fromBytes reads the file's bytes in place); and that form.
  static std::string inconsistency(const Parts& parts);
  void dequantiseBasis(const uint8_t* int16Values);
  std::vector<int16_t> quantisedBasis() const;
};

struct ShapeModel::Prefix {
  ShapeModel model;
  std::size_t fileBytes = 0;  // the whole file's size, as its header gives it
};

// Added to every ridge λ (standardised units) by the trainer and by conditioning alike, so the
// normal equations stay solvable at λ = 0 and conditioning reproduces the stored regression.
inline constexpr double kRidgeJitter = 1e-10;

// The conditional Gaussian of the model's (W, P) given that the measurements `given` (indices
// into the model's measurement order) have `values`: the weights' conditional mean, and every
// measurement's conditional mean and SD (given ones: their value, SD 0). The given block gets
// the model's ridge, Σ_SS + (λ + jitter)·diag(Σ_SS), so with all M given the weights equal
// regress(values) — the full regression is the special case, not a second code path.
struct Conditional {
  Eigen::VectorXd weights;
  Eigen::VectorXd measurementMean;
  Eigen::VectorXd measurementSd;
};
Conditional conditionOnMeasurements(const ShapeModel& model, const std::vector<int>& given,
                                    const Eigen::VectorXd& values);

// How far the conditional body (conditionOnMeasurements' weights) is expected to lie from a body
// of the population with those measurements, under the model's own joint Gaussian: the mean over
// vertices of the RMS distance (mm). If the population were that Gaussian no estimate from
// `given` could do better on average (the conditional mean minimises the expected squared
// error), so it is the floor to read the measured vertex errors against. The PCA truncation's
// share (the model's reconstruction error) is not in it.
double expectedConditionalVertexRms(const ShapeModel& model, const std::vector<int>& given);

}  // namespace bodyfit
