// Stage 2 (docs/method.md §4): per-vertex refinement of a body so that it has the requested
// measurements, going beyond the space the shape model spans, with a smoothness prior on the
// displacement from the start mesh.
//
// The solver (docs/stage2.md): the minimum-energy displacement
// Δ = X − X_start in the metric A = 4L + 2μI + 2βLᵀL (L the uniform graph Laplacian), with the
// requested measurements as (slightly damped) constraints, solved by Gauss–Newton / SQP steps. A
// is factored once per topology, in Refiner::create. The girth planes are re-cut and the hulls
// rebuilt between outer iterations.
//
// Units: millimetres; body_mass in kilograms.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bodyfit/measure.h"
#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit {

// Fixed per Refiner: the prior matrix A is built from them and factored once. A different μ or β
// needs another Refiner.
struct RefinerOptions {
  // Anchor weight: the 2μI term. Stops the membrane's near-null modes (rigid shifts of limbs)
  // from moving legs and feet (stage2.md §1: 3.8 mm drift without it), and sets how far a change
  // spreads. Its 1e-2 still moved the ankles 1.7 mm for a waist/hip change on heavy
  // bodies; 5e-2 keeps them under 0.5 mm for ~13 % more umbrella (docs/stage2.md).
  double mu = 5e-2;
  // Bi-Laplacian weight: the 2βLᵀL term. Removes point spikes at sharp hull corners.
  double beta = 1.0;
  // The soles: template vertices within floorBandMm of its lowest point get an extra anchor
  // 2κI, κ = floorAnchor (0 disables). Heights are measured from the lowest vertex, a minimum
  // that jumps between sole vertices when the feet move; without this the solver lowers every
  // height at once by lifting the lowest vertex, another one takes its place, and all heights
  // miss by the same few millimetres. Pinned soles keep the body standing where it stood.
  double floorAnchor = 100;
  double floorBandMm = 5;
};

// One requested measurement: an index into the Measurer's definitions and the value wanted (mm,
// kg for body_mass).
struct RefineTarget {
  int measurement = -1;
  double value = 0;
};

struct RefineOptions {
  // Outer iterations: each one re-measures (re-cuts the girths) and takes a step. The run stops
  // as soon as every requested measurement is within its tolerance, so the cap only costs time
  // on hard requests (docs/stage2.md: 3 leaves 20 of 60 test cases short of 0.5 mm, 8 leaves 4).
  int maxOuterIterations = 8;
  // Converged when every |achieved − target| ≤ toleranceMm (lengths) / toleranceKg (body_mass).
  double toleranceMm = 0.5;
  double toleranceKg = 0.05;
  // Stop before starting an outer iteration once this much time has passed (0: no budget), or
  // when `cancel` returns true. The result is then the last iterate, flagged.
  double timeBudgetMs = 0;
  std::function<bool()> cancel;

  // GN steps per outer iteration on the frozen cut (1 or 2). The second reuses the first's
  // factorised constraint block; more than one is rarely worth it (stage2.md §1: re-cut).
  int innerSteps = 1;
  // Later outer iterations keep the first iteration's constraint block and directions (a chord
  // step) instead of forming new ones from the re-cut mesh's gradients. The residual is still
  // re-measured on a re-cut mesh every time, so the fixed point is the same; each later iteration
  // costs one backward solve instead of m forward solves and one backward solve.
  bool reuseJacobian = true;
  // Levenberg–Marquardt damping ρ, relative to the diagonal of the constraint block:
  // (G + ρ·diag G) δz = b − G z. Keeps near-dependent or inconsistent requests finite; applied
  // to the change of multipliers, so it slows convergence slightly but leaves no bias.
  double damping = 1e-5;
  // Trust region on the total displacement: a step that would move any vertex further than this
  // from the start is scaled down (an impossible request then stays plausible and is reported).
  double maxDisplacementMm = 100;
  // Halvings of a step whose re-measured result is not acceptable (meritIncrease), before the
  // run stops as stalled.
  int backtracking = 3;
  // A step is accepted when its merit Σ (error / tolerance)² is below meritIncrease × the best
  // merit so far (non-monotone; 1 is a plain monotone line search). The best iterate is what is
  // returned.
  double meritIncrease = 10;
};

// One requested measurement after refinement.
struct RefinedMeasurement {
  int measurement = -1;
  std::string name;
  double target = 0;
  double start = 0;     // on the start mesh
  double achieved = 0;  // re-measured on the output mesh with the same engine
  double error = 0;     // achieved − target
  double tolerance = 0;
  bool withinTolerance = false;  // |error| ≤ tolerance (the solver's, not the ISO allowance)
};

enum class RefineStop {
  kConverged,          // every requested measurement within its tolerance
  kIterationLimit,     // maxOuterIterations used up
  kTimeBudget,         // timeBudgetMs exceeded
  kCancelled,          // cancel() returned true
  kMeasurementFailed,  // an iterate could not be measured (a plane missed it): last good one kept
  kNumericalFailure,   // a solve gave non-finite values: last good iterate kept
  kStalled,            // no step nor its halves was acceptable: best iterate kept
};
const char* refineStopName(RefineStop stop);

// How the output differs from the start (Δ_i = p_i − p_i^start), for reports and tests.
struct DisplacementStats {
  double meanMm = 0;
  double maxMm = 0;
  // max_i |Δ_i − mean_{j ∈ N(i)} Δ_j|: the umbrella (uniform Laplacian) of the displacement.
  double maxLaplacianMm = 0;
  // max over edges of |Δ_i − Δ_j| and of | |e_out| / |e_start| − 1 |.
  double maxEdgeDifferenceMm = 0;
  double maxEdgeStretch = 0;
};

struct Refinement {
  Mesh mesh;
  std::vector<RefinedMeasurement> requested;  // in request order
  std::vector<double> values;                 // every measurement on the output, definition order
  int iterations = 0;                         // outer iterations that took a step
  bool allWithinTolerance = false;            // every request withinTolerance (stop kConverged)
  RefineStop stop = RefineStop::kIterationLimit;
  bool displacementCapped = false;  // the trust region (maxDisplacementMm) cut a step
  // One line per request outside its tolerance: "waist_circumference: 1796.2 mm short of 2700.0".
  std::vector<std::string> outsideTolerance;
  // Largest |error| / tolerance before each outer iteration and at the end.
  std::vector<double> worstErrorHistory;
  DisplacementStats displacement;
  double totalMs = 0;
  double measureMs = 0;  // inside the measurement engine
  double solveMs = 0;    // everything else
};

// What building the prior cost (docs/stage2.md §1: build it per model at load, or cache it).
struct RefinerFactorStats {
  std::size_t vertices = 0;
  std::size_t soleVertices = 0;    // anchored by floorAnchor
  std::size_t factorNonZeros = 0;  // strictly lower entries of the LDLᵀ factor
  std::size_t factorBytes = 0;     // factor + diagonal + permutation, as held
  double assemblyMs = 0;           // half-edge connectivity, Laplacian and A
  double factorMs = 0;             // ordering (AMD), symbolic analysis and numeric LDLᵀ
  double orderingMs = 0;           // the ordering and symbolic part of factorMs
};

class Refiner {
 public:
  // Builds the uniform Laplacian from the template's edges, assembles A and factors it (sparse
  // LDLᵀ, AMD ordering). `measurer` must belong to the same template. InvalidArgument when they
  // disagree or the options are not finite and ≥ 0 (μ > 0); OptimizationFailed if A does not
  // factor.
  static Result<Refiner> create(const Mesh& templateMesh, const Measurer& measurer,
                                RefinerOptions options = {});

  // Refines `start` (the template's topology) towards `targets`; measurements not named stay
  // free. InvalidArgument for a bad body, an unknown or repeated index, or a target that is not
  // finite and positive; errors of the measurement engine on `start` (NoIntersection) pass
  // through. Everything after that is a result: missed targets, stops and caps are flags, and the
  // mesh is always finite. Thread-safe: the Refiner is immutable.
  Result<Refinement> refine(const Mesh& start, const std::vector<RefineTarget>& targets,
                            const RefineOptions& options = {}) const;

  const RefinerOptions& options() const;
  const RefinerFactorStats& factorStats() const;
  const Measurer& measurer() const;

  // Solves A x = b for one coordinate (n values) with the held factor. For tests.
  std::vector<double> solvePrior(const std::vector<double>& b) const;

  struct Impl;  // refine_internal.h

 private:
  explicit Refiner(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const Impl> impl_;
};

}  // namespace bodyfit
