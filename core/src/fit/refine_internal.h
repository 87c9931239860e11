// The Refiner's state and the helpers of its solver (refine.cpp). Private to the core.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "bodyfit/halfedge.h"
#include "bodyfit/refine.h"
#include "util/stopwatch.h"

namespace bodyfit {

struct Refiner::Impl {
  explicit Impl(Measurer m) : measurer(std::move(m)) {}

  RefinerOptions options;
  Measurer measurer;
  uint32_t n = 0;
  std::vector<std::vector<uint32_t>> neighbours;     // sorted 1-rings
  std::vector<std::pair<uint32_t, uint32_t>> edges;  // undirected, first < second

  // P A Pᵀ = L D Lᵀ with L unit lower triangular, stored by columns without its diagonal (CSC),
  // copied out of Eigen's SimplicialLDLT so the solves can run three coordinates at once and skip
  // the zero part of sparse right-hand sides. Vertex v is row perm[v] of the permuted system.
  std::vector<int> colStart;         // n + 1
  std::vector<int> rowIndex;         // row of each entry, or (narrowRows) in rowIndex16:
  std::vector<uint16_t> rowIndex16;  // half the bytes to stream when n ≤ 65536
  bool narrowRows = false;
  // Single precision: the solves are bound by streaming the factor from memory, and halving it
  // halves them. The solves accumulate in double, and G and the displacement use the same
  // rounded factor, so the linear model stays exactly consistent; the prior is then
  // L̃DL̃ᵀ, within ~1e-7 of A entrywise.
  std::vector<float> lower;
  std::vector<double> diagonal;  // D
  std::vector<uint32_t> perm;

  RefinerFactorStats stats;
};

namespace refine_detail {

using Clock = Stopwatch;

// A checked target with its tolerance and the scale that makes residuals dimensionless (in
// tolerances), so millimetres and kilograms weigh alike in the solvers.
struct Request {
  int index = -1;
  double target = 0;
  double tolerance = 0;
  MeasurementKind kind = MeasurementKind::kHeight;
};

// Positions as doubles, xyz interleaved.
std::vector<double> positionsOf(const Mesh& mesh);
// `like` with its positions replaced (rounded to float, as every Mesh holds them).
Mesh withPositions(const Mesh& like, const std::vector<double>& x);

// Worst |value − target| / tolerance over the requests.
double worstError(const std::vector<Request>& requests, const std::vector<double>& values);

// True (with the reason) when the time budget is spent or the caller cancelled.
bool shouldStop(const RefineOptions& options, const Clock& clock, RefineStop& why);

// Measurement-engine time is tracked separately from solver time.
struct Timed {
  double measureMs = 0;
  Result<std::vector<MeasurementResult>> measure(const Measurer& m, const Mesh& body,
                                                 bool gradients);
};

// The solver. `start` is checked and `startMeasured` holds its measurements with gradients. It
// returns the final mesh with its values re-measured by the same engine and leaves the
// bookkeeping (per-measurement report, statistics) to the driver.
struct SolverOutput {
  Mesh mesh;
  std::vector<double> values;
  int iterations = 0;
  RefineStop stop = RefineStop::kIterationLimit;
  bool capped = false;
  std::vector<double> history;
  double measureMs = 0;
};
// The outer loop's stop tests: appends the worst error to out.history
// and returns true, with out.stop set, when every request is met, after maxOuterIterations
// iterations, or when the time budget is spent or the caller cancelled.
bool outerLoopDone(int iteration, const std::vector<Request>& requests,
                   const std::vector<double>& values, const RefineOptions& options,
                   const Clock& clock, SolverOutput& out);
SolverOutput refineGaussNewton(const Refiner::Impl& impl, const Mesh& start,
                               std::vector<MeasurementResult> startMeasured,
                               const std::vector<Request>& requests, const RefineOptions& options,
                               const Clock& clock);

}  // namespace refine_detail
}  // namespace bodyfit
