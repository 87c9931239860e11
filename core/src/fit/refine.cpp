// Stage 2, per-vertex refinement: constrained Gauss–Newton with a prefactored smoothness prior.
//
// Implements the refinement stage of Wuhrer & Shu, "Estimating 3D Human Shapes from Measurements"
// (Machine Vision and Applications 24(6), 2013, §4: extrapolate beyond the shape space with a
// smoothness prior on the displacement), solved as docs/stage2.md §1 measured works best:
// instead of L-BFGS on (1 − λ)E_m + λE_s, take the λ → 0 limit, i.e. the requested measurements
// become constraints and the displacement Δ = X − X_start is the one of least prior energy
//   min ½ ΔᵀAΔ  s.t.  m_i(X_start + Δ) = t_i,     A = 4L + 2μI + 2βLᵀL (+ 2κ on the soles)
// per coordinate (L the uniform graph Laplacian: 4L is the Hessian of the paper's E_s, μ anchors
// rigid drift, β suppresses spikes at hull corners, κ keeps the feet on the floor the heights are
// measured from). A depends only on the topology, so it is factored once (Refiner::create).
//
// Each outer iteration re-measures (re-cuts the girth planes, rebuilds the hulls) and takes an
// SQP step in closed form, with rows scaled by 1/tolerance so millimetres and kilograms compare:
//   Δ = A⁻¹Jᵀz,   (J A⁻¹ Jᵀ + ρ·diag) (z − z_k) = J Δ_k + (t − m_k) − J A⁻¹ Jᵀ z_k
// (Levenberg–Marquardt damping on the change of multipliers: near-dependent or inconsistent
// requests stay finite, and the fixed point carries no damping bias). The m × m block
// G = J A⁻¹ Jᵀ is assembled from forward solves only (A⁻¹ = Pᵀ L⁻ᵀ D⁻¹ L⁻¹ P, so G = Wᵀ D⁻¹ W
// with W = L⁻¹ P Jᵀ), which are cheap because each J row touches a few hundred vertices and a
// column-oriented forward solve only visits the rows it reaches; Δ then costs one backward solve
// with the three coordinates interleaved. This is stage2.md §1's "work in the small
// measurement-space block directly", so the cost barely grows with the number of measurements.
//
// Two measured departures from its prototype (docs/stage2.md §5 has the numbers):
//  - Later iterations are chord steps: the first linearisation's G and W with the re-cut mesh's
//    residual. Same fixed point, one backward solve per iteration, and on the 60 test cases it
//    converged more often than relinearising every time (whose directions chase hull points and
//    geodesic kinks that change from one cut to the next).
//  - Steps are accepted on the re-measured merit Σ (error / tolerance)², non-monotonically (up to
//    meritIncrease × the best so far, halving otherwise), and the best iterate is returned: a
//    re-cut can jump to another branch (a girth loop that merged with the arms splits off), and
//    the linear model cannot see that coming.
#include <Eigen/Dense>
#include <Eigen/OrderingMethods>
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <set>

#include "fit/refine_internal.h"
#include "util/text.h"

namespace bodyfit {

using refine_detail::Clock;
using refine_detail::Request;
using refine_detail::SolverOutput;

const char* refineStopName(RefineStop stop) {
  switch (stop) {
    case RefineStop::kConverged:
      return "converged";
    case RefineStop::kIterationLimit:
      return "iteration limit";
    case RefineStop::kTimeBudget:
      return "time budget";
    case RefineStop::kCancelled:
      return "cancelled";
    case RefineStop::kMeasurementFailed:
      return "measurement failed";
    case RefineStop::kNumericalFailure:
      return "numerical failure";
    case RefineStop::kStalled:
      return "stalled";
  }
  return "unknown";
}

namespace refine_detail {

std::vector<double> positionsOf(const Mesh& mesh) {
  return std::vector<double>(mesh.positions.begin(), mesh.positions.end());
}

Mesh withPositions(const Mesh& like, const std::vector<double>& x) {
  Mesh out;
  out.indices = like.indices;
  out.positions.resize(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) out.positions[i] = static_cast<float>(x[i]);
  return out;
}

double worstError(const std::vector<Request>& requests, const std::vector<double>& values) {
  double worst = 0;
  for (const Request& r : requests)
    worst = std::max(worst, std::abs(values[r.index] - r.target) / r.tolerance);
  return worst;
}

bool shouldStop(const RefineOptions& options, const Clock& clock, RefineStop& why) {
  if (options.cancel && options.cancel()) {
    why = RefineStop::kCancelled;
    return true;
  }
  if (options.timeBudgetMs > 0 && clock.ms() >= options.timeBudgetMs) {
    why = RefineStop::kTimeBudget;
    return true;
  }
  return false;
}

bool outerLoopDone(int iteration, const std::vector<Request>& requests,
                   const std::vector<double>& values, const RefineOptions& options,
                   const Clock& clock, SolverOutput& out) {
  out.history.push_back(worstError(requests, values));
  if (out.history.back() <= 1) {
    out.stop = RefineStop::kConverged;
    return true;
  }
  if (iteration >= options.maxOuterIterations) {
    out.stop = RefineStop::kIterationLimit;
    return true;
  }
  return shouldStop(options, clock, out.stop);
}

Result<std::vector<MeasurementResult>> Timed::measure(const Measurer& m, const Mesh& body,
                                                      bool gradients) {
  Clock clock;
  auto r = m.measureDetailed(body, gradients, false);
  measureMs += clock.ms();
  return r;
}

namespace {

std::vector<double> valuesOf(const std::vector<MeasurementResult>& measured) {
  std::vector<double> v(measured.size());
  for (std::size_t i = 0; i < measured.size(); ++i) v[i] = measured[i].value;
  return v;
}

bool allFinite(const std::vector<double>& x) {
  for (double v : x)
    if (!std::isfinite(v)) return false;
  return true;
}

// W_i = L⁻¹ P J_iᵀ for one constraint row, three coordinates interleaved, kept sparse: the rows it
// reaches (ascending) and their values.
struct ForwardColumn {
  std::vector<uint32_t> rows;
  std::vector<double> values;  // 3 per row
};

// Solves L w = work in place for an n × 3 right-hand side held interleaved in `work` (permuted
// order), moving the result into `out` and leaving `work` zero. Column-oriented, so a row that
// is still zero when reached costs one test: the work is proportional to the reach of the
// right-hand side in the factor's graph, not to the factor's size.
template <typename Row>
void forwardSparse(const Refiner::Impl& f, const Row* rows, std::vector<double>& work,
                   ForwardColumn& out) {
  out.rows.clear();
  out.values.clear();
  const float* values = f.lower.data();
  for (uint32_t k = 0; k < f.n; ++k) {
    double* wk = &work[3 * k];
    if (wk[0] == 0 && wk[1] == 0 && wk[2] == 0) continue;
    const double a = wk[0], b = wk[1], c = wk[2];
    for (int p = f.colStart[k]; p < f.colStart[k + 1]; ++p) {
      double* wr = &work[3 * static_cast<std::size_t>(rows[p])];
      const double l = values[p];
      wr[0] -= l * a;
      wr[1] -= l * b;
      wr[2] -= l * c;
    }
    out.rows.push_back(k);
    out.values.insert(out.values.end(), {a, b, c});
    wk[0] = wk[1] = wk[2] = 0;  // rows above k are never touched again
  }
}

void forwardSparse(const Refiner::Impl& f, std::vector<double>& work, ForwardColumn& out) {
  if (f.narrowRows)
    forwardSparse(f, f.rowIndex16.data(), work, out);
  else
    forwardSparse(f, f.rowIndex.data(), work, out);
}

// Solves Lᵀ x = u in place, u interleaved n × 3 in permuted order.
template <typename Row>
void backwardDense(const Refiner::Impl& f, const Row* rows, std::vector<double>& u) {
  const float* values = f.lower.data();
  for (uint32_t k = f.n; k-- > 0;) {
    // Two sets of accumulators: the sums are latency-bound chains otherwise.
    double a0 = 0, b0 = 0, c0 = 0, a1 = 0, b1 = 0, c1 = 0;
    int p = f.colStart[k];
    const int end = f.colStart[k + 1];
    for (; p + 1 < end; p += 2) {
      const double* x0 = &u[3 * static_cast<std::size_t>(rows[p])];
      const double* x1 = &u[3 * static_cast<std::size_t>(rows[p + 1])];
      const double l0 = values[p], l1 = values[p + 1];
      a0 += l0 * x0[0];
      b0 += l0 * x0[1];
      c0 += l0 * x0[2];
      a1 += l1 * x1[0];
      b1 += l1 * x1[1];
      c1 += l1 * x1[2];
    }
    if (p < end) {
      const double* x0 = &u[3 * static_cast<std::size_t>(rows[p])];
      a0 += values[p] * x0[0];
      b0 += values[p] * x0[1];
      c0 += values[p] * x0[2];
    }
    u[3 * k] -= a0 + a1;
    u[3 * k + 1] -= b0 + b1;
    u[3 * k + 2] -= c0 + c1;
  }
}

void backwardDense(const Refiner::Impl& f, std::vector<double>& u) {
  if (f.narrowRows)
    backwardDense(f, f.rowIndex16.data(), u);
  else
    backwardDense(f, f.rowIndex.data(), u);
}

// The constraint rows of one linearisation (scaled by 1/tolerance), already pushed through the
// factor: W_i, the block G, and what it takes to map multipliers z to a displacement.
class Linearisation {
 public:
  // `rows` are ∂m_i/∂p of the requested measurements, unscaled.
  Linearisation(const Refiner::Impl& f, const std::vector<Request>& requests,
                std::vector<SparseGradient> rows, std::vector<double>& work)
      : f_(f), rows_(std::move(rows)), columns_(requests.size()) {
    const std::size_t m = requests.size();
    for (std::size_t i = 0; i < m; ++i) {
      const SparseGradient& g = rows_[i];
      const double s = 1 / requests[i].tolerance;
      for (Eigen::Vector3d& d : rows_[i].d) d *= s;
      for (std::size_t q = 0; q < g.vertices.size(); ++q) {
        double* w = &work[3 * f.perm[g.vertices[q]]];
        for (int c = 0; c < 3; ++c) w[c] += g.d[q][c];
      }
      forwardSparse(f, work, columns_[i]);
    }
    // G_ij = Σ_k W_i[k]·W_j[k] / D_k over the rows both reach: scatter W_i / D densely, then walk
    // W_j's rows.
    G_.setZero(m, m);
    for (std::size_t i = 0; i < m; ++i) {
      const ForwardColumn& ci = columns_[i];
      for (std::size_t q = 0; q < ci.rows.size(); ++q) {
        const double invD = 1 / f.diagonal[ci.rows[q]];
        for (int c = 0; c < 3; ++c) work[3 * ci.rows[q] + c] = ci.values[3 * q + c] * invD;
      }
      for (std::size_t j = i; j < m; ++j) {
        const ForwardColumn& cj = columns_[j];
        double sum = 0;
        for (std::size_t q = 0; q < cj.rows.size(); ++q) {
          const double* w = &work[3 * cj.rows[q]];
          sum +=
              w[0] * cj.values[3 * q] + w[1] * cj.values[3 * q + 1] + w[2] * cj.values[3 * q + 2];
        }
        G_(i, j) = G_(j, i) = sum;
      }
      for (uint32_t r : ci.rows) work[3 * r] = work[3 * r + 1] = work[3 * r + 2] = 0;
    }
  }

  const Eigen::MatrixXd& block() const { return G_; }

  // Ĵ Δ, Δ interleaved by vertex.
  Eigen::VectorXd apply(const std::vector<double>& delta) const {
    Eigen::VectorXd out(rows_.size());
    for (std::size_t i = 0; i < rows_.size(); ++i) {
      const SparseGradient& g = rows_[i];
      double sum = 0;
      for (std::size_t q = 0; q < g.vertices.size(); ++q)
        for (int c = 0; c < 3; ++c) sum += g.d[q][c] * delta[3 * g.vertices[q] + c];
      out[i] = sum;
    }
    return out;
  }

  // (G + ρ·diag G)⁻¹ b. A row whose gradient vanished (diagonal 0) gets a tiny floor, not a
  // division by zero.
  Eigen::VectorXd solveBlock(const Eigen::VectorXd& b, double rho) const {
    Eigen::MatrixXd damped = G_;
    const double floor = 1e-12 * std::max(1.0, G_.diagonal().maxCoeff());
    for (Eigen::Index i = 0; i < damped.rows(); ++i)
      damped(i, i) = std::max(G_(i, i), floor) * (1 + rho);
    return damped.ldlt().solve(b);
  }

  // Δ = A⁻¹ Ĵᵀ z = Pᵀ L⁻ᵀ D⁻¹ (Σ z_i W_i), into `delta` (interleaved by vertex).
  void displacement(const Eigen::VectorXd& z, std::vector<double>& u,
                    std::vector<double>& delta) const {
    std::fill(u.begin(), u.end(), 0.0);
    for (std::size_t i = 0; i < columns_.size(); ++i) {
      const ForwardColumn& ci = columns_[i];
      for (std::size_t q = 0; q < ci.rows.size(); ++q)
        for (int c = 0; c < 3; ++c) u[3 * ci.rows[q] + c] += z[i] * ci.values[3 * q + c];
    }
    for (uint32_t k = 0; k < f_.n; ++k)
      for (int c = 0; c < 3; ++c) u[3 * k + c] /= f_.diagonal[k];
    backwardDense(f_, u);
    for (uint32_t v = 0; v < f_.n; ++v)
      for (int c = 0; c < 3; ++c) delta[3 * v + c] = u[3 * f_.perm[v] + c];
  }

 private:
  const Refiner::Impl& f_;
  std::vector<SparseGradient> rows_;  // scaled copies: the engine's results are replaced
  std::vector<ForwardColumn> columns_;
  Eigen::MatrixXd G_;
};

// The factor that scales Δ so no vertex moves further than `cap` (1 when none does).
double capScale(const std::vector<double>& delta, double cap) {
  double worst2 = 0;
  for (std::size_t v = 0; v + 2 < delta.size(); v += 3)
    worst2 = std::max(
        worst2, delta[v] * delta[v] + delta[v + 1] * delta[v + 1] + delta[v + 2] * delta[v + 2]);
  return worst2 <= cap * cap ? 1.0 : cap / std::sqrt(worst2);
}

// Scaled residuals (t − m) / tolerance.
Eigen::VectorXd residuals(const std::vector<Request>& requests, const std::vector<double>& values) {
  Eigen::VectorXd r(requests.size());
  for (std::size_t i = 0; i < requests.size(); ++i)
    r[i] = (requests[i].target - values[requests[i].index]) / requests[i].tolerance;
  return r;
}

}  // namespace

SolverOutput refineGaussNewton(const Refiner::Impl& impl, const Mesh& start,
                               std::vector<MeasurementResult> startMeasured,
                               const std::vector<Request>& requests, const RefineOptions& options,
                               const Clock& clock) {
  SolverOutput out;
  Timed timed;
  const std::size_t size = 3 * static_cast<std::size_t>(impl.n);
  const std::vector<double> x0 = positionsOf(start);
  std::vector<double> work(size, 0.0), u(size), x(size), step(size);
  // The accepted iterate: its mesh, Δ (as placed, before float rounding), multipliers (Δ ≈ Y z:
  // the warm start of the next block solve), measurements (with gradients when `fresh`) and merit
  // Σ (error / tolerance)².
  Mesh current = start;
  std::vector<double> delta(size, 0.0);
  std::vector<MeasurementResult> measured = std::move(startMeasured);
  bool haveGradients = true;
  std::vector<double> values = valuesOf(measured);
  auto merit = [&](const std::vector<double>& v) { return residuals(requests, v).squaredNorm(); };
  double currentMerit = merit(values);
  // The best iterate seen, returned if the run ends somewhere worse.
  double bestMerit = currentMerit;
  Mesh best = start;
  std::vector<double> bestValues = values;
  std::unique_ptr<Linearisation> lin;
  Eigen::VectorXd z = Eigen::VectorXd::Zero(requests.size());

  auto meshOf = [&](const std::vector<double>& dd) {
    for (std::size_t i = 0; i < size; ++i) x[i] = x0[i] + dd[i];
    return withPositions(start, x);
  };

  for (int k = 0;; ++k) {
    if (outerLoopDone(k, requests, values, options, clock, out)) break;

    bool accepted = false, failed = false;
    for (int attempt = 0; attempt < 2 && !accepted; ++attempt) {
      // Fresh at the start, when asked to be every time, and when a chord step (and all its
      // halvings) failed: then the first linearisation no longer describes the body.
      const bool fresh = !lin || !options.reuseJacobian || attempt > 0;
      if (fresh && !haveGradients) {
        auto again = timed.measure(impl.measurer, current, true);
        if (!again.isOk()) break;
        measured = std::move(again).value();
        haveGradients = true;
      }
      Eigen::VectorXd zNew;
      std::vector<double> deltaNew(size);
      if (fresh) {
        // SQP step at the current cut: the least-energy Δ in the span of the new directions
        // A⁻¹Ĵᵀ meeting the linearised constraints (re-projected, not accumulated), solved for
        // the change of multipliers so the damping costs no bias at the fixed point.
        std::vector<double> measuredDelta = positionsOf(current);  // what the engine saw
        for (std::size_t i = 0; i < size; ++i) measuredDelta[i] -= x0[i];
        std::vector<SparseGradient> rows;
        for (const Request& r : requests) rows.push_back(measured[r.index].gradient);
        lin = std::make_unique<Linearisation>(impl, requests, std::move(rows), work);
        zNew = z + lin->solveBlock(
                       lin->apply(measuredDelta) + residuals(requests, values) - lin->block() * z,
                       options.damping);
        lin->displacement(zNew, u, deltaNew);
      } else {
        // Chord step: the last linearisation's block and directions, the residual of the
        // re-cut mesh. Same fixed point (the constraints), a fraction of the cost.
        const Eigen::VectorXd dz = lin->solveBlock(residuals(requests, values), options.damping);
        zNew = z + dz;
        lin->displacement(dz, u, step);
        for (std::size_t i = 0; i < size; ++i) deltaNew[i] = delta[i] + step[i];
      }
      const double scale = capScale(deltaNew, options.maxDisplacementMm);
      if (scale < 1) {
        out.capped = true;
        zNew *= scale;
        for (double& d : deltaNew) d *= scale;
      }
      if (!zNew.allFinite() || !allFinite(deltaNew)) {
        out.stop = RefineStop::kNumericalFailure;
        break;
      }

      // A second step on the same frozen cut: the residual is the frozen-cut model's at the new
      // point, so it corrects the nonlinearity of the segment lengths, never the cut itself.
      for (int inner = 1; inner < options.innerSteps; ++inner) {
        const Mesh next = meshOf(deltaNew);
        auto plain = timed.measure(impl.measurer, next, false);
        if (!plain.isOk()) break;
        std::vector<double> frozen = valuesOf(plain.value());
        bool ok = true;
        for (const Request& r : requests) {
          if (r.kind != MeasurementKind::kGirth) continue;
          Clock c;
          auto g = impl.measurer.frozenGirth(current, next, r.index);
          timed.measureMs += c.ms();
          if (g.isOk()) frozen[r.index] = g.value();
          ok = ok && g.isOk();
        }
        if (!ok) break;
        const Eigen::VectorXd dz = lin->solveBlock(residuals(requests, frozen), options.damping);
        lin->displacement(dz, u, step);
        for (std::size_t i = 0; i < size; ++i) step[i] += deltaNew[i];
        if (!dz.allFinite() || !allFinite(step) || capScale(step, options.maxDisplacementMm) < 1)
          break;
        zNew += dz;
        deltaNew.swap(step);
      }

      // Re-cut the candidate and accept it only if the measurements improved; otherwise halve
      // the step. A re-cut can switch branch (a loop that merged with an arm splits off, a hull
      // point jumps to the buttocks): the linear model knows nothing of that, the merit does.
      // Gradients are taken only when the next step will want them (no chord).
      const bool gradients = !options.reuseJacobian;
      double fraction = 1;
      for (int tries = 0; tries <= options.backtracking && !accepted; ++tries, fraction /= 2) {
        std::vector<double> deltaTry(size);
        for (std::size_t i = 0; i < size; ++i)
          deltaTry[i] = delta[i] + fraction * (deltaNew[i] - delta[i]);
        Mesh next = meshOf(deltaTry);
        auto remeasured = timed.measure(impl.measurer, next, gradients);
        if (!remeasured.isOk()) {
          failed = true;  // a plane missed the candidate: a shorter step may not
          continue;
        }
        std::vector<double> tryValues = valuesOf(remeasured.value());
        const double tryMerit = merit(tryValues);
        // Non-monotone: a step may make things worse by a bounded factor (a re-cut that moves
        // a hull onto a new branch is often the way to the solution), never without bound.
        if (!(tryMerit < options.meritIncrease * bestMerit) || !(tryMerit < 1e300)) continue;
        accepted = true;
        z += fraction * (zNew - z);
        delta = std::move(deltaTry);
        current = std::move(next);
        measured = std::move(remeasured).value();
        haveGradients = gradients;
        values = std::move(tryValues);
        currentMerit = tryMerit;
        if (currentMerit < bestMerit) {
          bestMerit = currentMerit;
          best = current;
          bestValues = values;
        }
      }
      if (fresh) break;  // a fresh step that failed will not do better a second time
    }
    if (out.stop == RefineStop::kNumericalFailure) break;
    if (!accepted) {
      out.stop = failed ? RefineStop::kMeasurementFailed : RefineStop::kStalled;
      break;
    }
    ++out.iterations;
  }
  if (bestMerit < currentMerit) {
    current = std::move(best);
    values = std::move(bestValues);
    out.history.push_back(worstError(requests, values));
  }
  out.mesh = std::move(current);
  out.values = std::move(values);
  out.measureMs = timed.measureMs;
  return out;
}

}  // namespace refine_detail

// ---------------------------------------------------------------------------------------------

Result<Refiner> Refiner::create(const Mesh& templateMesh, const Measurer& measurer,
                                RefinerOptions options) {
  Clock clock;
  if (!(std::isfinite(options.mu) && options.mu > 0 && std::isfinite(options.beta) &&
        options.beta >= 0 && std::isfinite(options.floorAnchor) && options.floorAnchor >= 0 &&
        std::isfinite(options.floorBandMm) && options.floorBandMm >= 0))
    return Status(ErrorCode::kInvalidArgument,
                  "refiner options: mu must be finite and > 0; beta, floorAnchor and floorBandMm "
                  "finite and >= 0");
  if (measurer.definitions().vertexCount != templateMesh.vertexCount())
    return Status(
        ErrorCode::kInvalidArgument,
        "the measurer belongs to a " + std::to_string(measurer.definitions().vertexCount) +
            "-vertex template, the template has " + std::to_string(templateMesh.vertexCount()));
  BODYFIT_ASSIGN_OR_RETURN(HalfedgeMesh topology, HalfedgeMesh::build(templateMesh));
  auto impl = std::make_shared<Impl>(measurer);
  impl->options = options;
  impl->n = topology.vertexCount();
  impl->neighbours = topology.vertexNeighbours();
  const int n = static_cast<int>(impl->n);
  for (uint32_t i = 0; i < impl->n; ++i)
    for (uint32_t j : impl->neighbours[i])
      if (i < j) impl->edges.emplace_back(i, j);

  // A's lower triangle, column by column from the 1- and 2-rings (no sparse products: they cost
  // more than the factorisation, and several times more in wasm). L is the uniform
  // (combinatorial) Laplacian, degree on the diagonal and −1 per edge; E_s of method.md §4 (both
  // ordered pairs) is 2ΔᵀLΔ, so its Hessian is 4L. Column j of L² is d_j L_j − Σ_{k∈N(j)} L_k.
  // The anchor is 2μ everywhere and 2(μ + κ) on the soles.
  double floorY = std::numeric_limits<double>::infinity();
  for (uint32_t v = 0; v < impl->n; ++v) floorY = std::min(floorY, templateMesh.vertex(v).y());
  std::vector<double> anchor(n, options.mu);
  for (uint32_t v = 0; v < impl->n; ++v)
    if (templateMesh.vertex(v).y() <= floorY + options.floorBandMm) {
      anchor[v] += options.floorAnchor;
      ++impl->stats.soleVertices;
    }
  const auto& ring = impl->neighbours;
  std::vector<int> outer(n + 1, 0), inner;
  std::vector<double> values, accumulated(n, 0.0);
  std::vector<int> mark(n, -1), touched;
  inner.reserve(static_cast<std::size_t>(n) * 12);
  values.reserve(static_cast<std::size_t>(n) * 12);
  const double b2 = 2 * options.beta;
  for (int j = 0; j < n; ++j) {
    touched.clear();
    auto add = [&](int i, double v) {
      if (i < j) return;  // lower triangle only
      if (mark[i] != j) {
        mark[i] = j;
        accumulated[i] = 0;
        touched.push_back(i);
      }
      accumulated[i] += v;
    };
    const double dj = static_cast<double>(ring[j].size());
    add(j, 4 * dj + 2 * anchor[j] + b2 * dj * dj);
    for (uint32_t k : ring[j]) {
      const double dk = static_cast<double>(ring[k].size());
      add(static_cast<int>(k), -4 - b2 * dj - b2 * dk);
      for (uint32_t m : ring[k]) add(static_cast<int>(m), b2);
    }
    std::sort(touched.begin(), touched.end());
    for (int i : touched) {
      inner.push_back(i);
      values.push_back(accumulated[i]);
    }
    outer[j + 1] = static_cast<int>(inner.size());
  }
  const Eigen::SparseMatrix<double> a = Eigen::Map<const Eigen::SparseMatrix<double>>(
      n, n, static_cast<Eigen::Index>(inner.size()), outer.data(), inner.data(), values.data());
  impl->stats.assemblyMs = clock.ms();

  Clock factorClock;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> ldlt;
  ldlt.analyzePattern(a);
  impl->stats.orderingMs = factorClock.ms();
  ldlt.factorize(a);
  if (ldlt.info() != Eigen::Success)
    return Status(ErrorCode::kOptimizationFailed, "the smoothness prior matrix did not factor");
  const auto& lower = ldlt.matrixL().nestedExpression();
  impl->colStart.assign(lower.outerIndexPtr(), lower.outerIndexPtr() + n + 1);
  impl->rowIndex.reserve(lower.nonZeros());
  impl->lower.reserve(lower.nonZeros());
  std::vector<int> start(n + 1, 0);
  // Keep the strictly lower part only (Eigen's LDLᵀ stores no unit diagonal, but do not rely on
  // it), compressed.
  for (int k = 0; k < n; ++k) {
    start[k] = static_cast<int>(impl->rowIndex.size());
    for (Eigen::SparseMatrix<double>::InnerIterator it(lower, k); it; ++it)
      if (it.row() > k) {
        impl->rowIndex.push_back(static_cast<int>(it.row()));
        impl->lower.push_back(static_cast<float>(it.value()));
      }
  }
  start[n] = static_cast<int>(impl->rowIndex.size());
  impl->colStart = std::move(start);
  if (n <= 65536) {
    impl->narrowRows = true;
    impl->rowIndex16.assign(impl->rowIndex.begin(), impl->rowIndex.end());
    std::vector<int>().swap(impl->rowIndex);
  }
  const Eigen::VectorXd d = ldlt.vectorD();  // returned by value
  impl->diagonal.assign(d.data(), d.data() + n);
  const auto& p = ldlt.permutationP().indices();
  impl->perm.resize(n);
  for (int v = 0; v < n; ++v) impl->perm[v] = static_cast<uint32_t>(p[v]);
  for (double d : impl->diagonal)
    if (!(d > 0) || !std::isfinite(d))
      return Status(ErrorCode::kOptimizationFailed,
                    "the smoothness prior is not positive definite");
  impl->stats.factorMs = factorClock.ms();
  impl->stats.vertices = impl->n;
  impl->stats.factorNonZeros = impl->lower.size();
  impl->stats.factorBytes =
      impl->lower.size() * sizeof(float) + impl->rowIndex.size() * sizeof(int) +
      impl->rowIndex16.size() * sizeof(uint16_t) + impl->colStart.size() * sizeof(int) +
      n * sizeof(double) + n * sizeof(uint32_t);
  return Refiner(std::move(impl));
}

const RefinerOptions& Refiner::options() const { return impl_->options; }
const RefinerFactorStats& Refiner::factorStats() const { return impl_->stats; }
const Measurer& Refiner::measurer() const { return impl_->measurer; }

std::vector<double> Refiner::solvePrior(const std::vector<double>& b) const {
  const Impl& f = *impl_;
  std::vector<double> u(3 * f.n, 0.0), x(f.n, 0.0);
  if (b.size() != f.n) return x;
  for (uint32_t v = 0; v < f.n; ++v) u[3 * f.perm[v]] = b[v];
  refine_detail::ForwardColumn w;
  refine_detail::forwardSparse(f, u, w);  // leaves u zero
  for (std::size_t q = 0; q < w.rows.size(); ++q)
    u[3 * w.rows[q]] = w.values[3 * q] / f.diagonal[w.rows[q]];
  refine_detail::backwardDense(f, u);
  for (uint32_t v = 0; v < f.n; ++v) x[v] = u[3 * f.perm[v]];
  return x;
}

namespace {

std::string formatValue(double v) { return messageNumber(v); }

DisplacementStats displacementStats(const Refiner::Impl& f, const Mesh& start, const Mesh& out) {
  DisplacementStats s;
  std::vector<Eigen::Vector3d> d(f.n);
  for (uint32_t v = 0; v < f.n; ++v) {
    d[v] = out.vertex(v) - start.vertex(v);
    const double len = d[v].norm();
    s.meanMm += len;
    s.maxMm = std::max(s.maxMm, len);
  }
  if (f.n > 0) s.meanMm /= f.n;
  for (uint32_t v = 0; v < f.n; ++v) {
    if (f.neighbours[v].empty()) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (uint32_t j : f.neighbours[v]) mean += d[j];
    mean /= static_cast<double>(f.neighbours[v].size());
    s.maxLaplacianMm = std::max(s.maxLaplacianMm, (d[v] - mean).norm());
  }
  for (const auto& [i, j] : f.edges) {
    s.maxEdgeDifferenceMm = std::max(s.maxEdgeDifferenceMm, (d[i] - d[j]).norm());
    const double before = (start.vertex(i) - start.vertex(j)).norm();
    const double after = (out.vertex(i) - out.vertex(j)).norm();
    if (before > 0) s.maxEdgeStretch = std::max(s.maxEdgeStretch, std::abs(after / before - 1));
  }
  return s;
}

}  // namespace

Result<Refinement> Refiner::refine(const Mesh& start, const std::vector<RefineTarget>& targets,
                                   const RefineOptions& options) const {
  const Clock clock;
  const Impl& f = *impl_;
  const MeasurementSet& set = f.measurer.definitions();
  auto finitePositive = [](double v) { return std::isfinite(v) && v > 0; };
  if (options.maxOuterIterations < 0 || !finitePositive(options.toleranceMm) ||
      !finitePositive(options.toleranceKg) || !(options.timeBudgetMs >= 0) ||
      options.innerSteps < 1 || options.innerSteps > 2 || options.backtracking < 0 ||
      !std::isfinite(options.damping) || options.damping < 0 ||
      !finitePositive(options.maxDisplacementMm))
    return Status(ErrorCode::kInvalidArgument,
                  "refine options out of range (iterations >= 0, tolerances and the displacement "
                  "cap > 0, innerSteps 1 or 2, damping >= 0)");
  std::vector<Request> requests;
  std::set<int> seen;
  for (const RefineTarget& t : targets) {
    if (t.measurement < 0 || static_cast<std::size_t>(t.measurement) >= set.measurements.size())
      return Status(ErrorCode::kInvalidArgument,
                    "refine target: no measurement with index " + std::to_string(t.measurement));
    const MeasurementDefinition& m = set.measurements[t.measurement];
    if (!seen.insert(t.measurement).second)
      return Status(ErrorCode::kInvalidArgument, "refine target '" + m.name + "' given twice");
    if (!finitePositive(t.value))
      return Status(ErrorCode::kInvalidArgument,
                    "refine target '" + m.name + "' must be finite and > 0");
    Request r;
    r.index = t.measurement;
    r.target = t.value;
    r.kind = m.kind;
    r.tolerance = m.kind == MeasurementKind::kVolume ? options.toleranceKg : options.toleranceMm;
    requests.push_back(r);
  }
  // The engine checks the triangle count and the coordinates when it measures `start`.
  if (start.vertexCount() != f.n)
    return Status(ErrorCode::kInvalidArgument,
                  "start body has " + std::to_string(start.vertexCount()) +
                      " vertices; the refiner's template has " + std::to_string(f.n));

  refine_detail::Timed timed;
  BODYFIT_ASSIGN_OR_RETURN(std::vector<MeasurementResult> startMeasured,
                           timed.measure(f.measurer, start, !requests.empty()));
  std::vector<double> startValues(startMeasured.size());
  for (std::size_t i = 0; i < startMeasured.size(); ++i) startValues[i] = startMeasured[i].value;

  SolverOutput solved = refine_detail::refineGaussNewton(f, start, std::move(startMeasured),
                                                         requests, options, clock);

  Refinement out;
  out.mesh = std::move(solved.mesh);
  out.values = std::move(solved.values);
  out.iterations = solved.iterations;
  out.stop = solved.stop;
  out.displacementCapped = solved.capped;
  out.worstErrorHistory = std::move(solved.history);
  out.allWithinTolerance = true;
  for (const Request& r : requests) {
    RefinedMeasurement rm;
    rm.measurement = r.index;
    rm.name = set.measurements[r.index].name;
    rm.target = r.target;
    rm.start = startValues[r.index];
    rm.achieved = out.values[r.index];
    rm.error = rm.achieved - rm.target;
    rm.tolerance = r.tolerance;
    rm.withinTolerance = std::abs(rm.error) <= r.tolerance;
    if (!rm.withinTolerance) {
      out.allWithinTolerance = false;
      const char* unit = r.kind == MeasurementKind::kVolume ? " kg" : " mm";
      out.outsideTolerance.push_back(rm.name + ": " + formatValue(std::abs(rm.error)) + unit +
                                     (rm.error < 0 ? " short of " : " over ") +
                                     formatValue(rm.target) + unit);
    }
    out.requested.push_back(std::move(rm));
  }
  out.displacement = displacementStats(f, start, out.mesh);
  out.measureMs = timed.measureMs + solved.measureMs;
  out.totalMs = clock.ms();
  out.solveMs = out.totalMs - out.measureMs;
  return out;
}

}  // namespace bodyfit
