// Stage 2 as the paper states it, kept to compare against the constrained Gauss–Newton default.
//
// Wuhrer & Shu, "Estimating 3D Human Shapes from Measurements" (MVA 24(6), 2013), §4 as restated
// in docs/method.md §4: minimise
//   E = (1 − λ) E_m(X) + λ E_s(X),   E_s = Σ_i Σ_{j∈N(i)} |Δp_i − Δp_j|²,   Δ = X − X_start,
//   E_m = Σ over the segments of every requested measurement of (|p_a − p_b|² − l_t²)²
// by L-BFGS (LBFGSpp) over all 3V coordinates. Euclidean measurements are one segment with l_t
// the target (heights: the vertical component above the lowest vertex); geodesics and girths are
// many, with the target spread in proportion to the current segment lengths,
// l_t(e) = L_target · l(e) / L_current. Girth segments join hull points q = (1 − t)p_a + t p_b
// with t and hull membership frozen; the planes are re-cut and the hulls rebuilt between outer
// iterations, and the segments re-spread. Optionally every term is divided by l_t⁴ (relative
// error). body_mass, which the paper does not have, is one "segment" of length
// massScaleMmPerKg × mass.
//
// The prototype of docs/stage2.md §1 measured this to need λ ≤ 0.1 and thousands of iterations for
// 1 mm, and to leave spikes when stopped early; docs/stage2.md has this implementation's numbers.
#include <LBFGS.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "fit/refine_internal.h"

namespace bodyfit::refine_detail {
namespace {

using Eigen::Vector3d;

struct Term {
  uint32_t vertex;
  double weight;
};

// A segment between two points, each a weighted sum of vertices (terms[aBegin, aEnd) and
// terms[aEnd, bEnd)).
struct Segment {
  uint32_t aBegin = 0, aEnd = 0, bEnd = 0;
  double target2 = 0;  // l_t²
  double weight = 1;   // 1, or 1 / l_t⁴ when normalised
  bool verticalOnly = false;
};

struct MassTerm {
  bool active = false;
  double perMm3 = 0;  // segment-length units per mm³: massScaleMmPerKg × density × 1e-9
  double target2 = 0;
  double weight = 1;
};

class PaperEnergy {
 public:
  PaperEnergy(const Refiner::Impl& f, const std::vector<double>& x0,
              const std::vector<uint32_t>& indices, double lambda)
      : f_(f), x0_(x0), indices_(indices), lambda_(lambda) {}

  std::vector<Term> terms;
  std::vector<Segment> segments;
  MassTerm mass;

  void clear() {
    terms.clear();
    segments.clear();
    mass = MassTerm();
  }

  // Adds a segment between the points `a` and `b`.
  void addSegment(const std::vector<Term>& a, const std::vector<Term>& b, double target,
                  bool normalise, bool verticalOnly) {
    Segment s;
    s.aBegin = static_cast<uint32_t>(terms.size());
    terms.insert(terms.end(), a.begin(), a.end());
    s.aEnd = static_cast<uint32_t>(terms.size());
    terms.insert(terms.end(), b.begin(), b.end());
    s.bEnd = static_cast<uint32_t>(terms.size());
    s.target2 = target * target;
    s.weight = normalise ? 1 / (s.target2 * s.target2) : 1;
    s.verticalOnly = verticalOnly;
    segments.push_back(s);
  }

  Vector3d point(const Eigen::VectorXd& delta, uint32_t begin, uint32_t end) const {
    Vector3d p = Vector3d::Zero();
    for (uint32_t k = begin; k < end; ++k) {
      const uint32_t v = terms[k].vertex;
      p += terms[k].weight *
           (Vector3d(x0_[3 * v], x0_[3 * v + 1], x0_[3 * v + 2]) + delta.segment<3>(3 * v));
    }
    return p;
  }

  // E_m alone (for reporting) and E with its gradient (for LBFGSpp).
  double operator()(const Eigen::VectorXd& delta, Eigen::VectorXd& grad) {
    grad.setZero(delta.size());
    const double wm = 1 - lambda_;
    double em = 0;
    for (const Segment& s : segments) {
      Vector3d e = point(delta, s.aBegin, s.aEnd) - point(delta, s.aEnd, s.bEnd);
      if (s.verticalOnly) e.x() = e.z() = 0;
      const double r = e.squaredNorm() - s.target2;
      em += s.weight * r * r;
      const Vector3d g = wm * 4 * s.weight * r * e;  // ∂/∂p_a; −g for p_b
      for (uint32_t k = s.aBegin; k < s.aEnd; ++k)
        grad.segment<3>(3 * terms[k].vertex) += terms[k].weight * g;
      for (uint32_t k = s.aEnd; k < s.bEnd; ++k)
        grad.segment<3>(3 * terms[k].vertex) -= terms[k].weight * g;
    }
    if (mass.active) {
      auto p = [&](uint32_t v) {
        return Vector3d(x0_[3 * v] + delta[3 * v], x0_[3 * v + 1] + delta[3 * v + 1],
                        x0_[3 * v + 2] + delta[3 * v + 2]);
      };
      double volume = 0;
      for (std::size_t t = 0; t + 2 < indices_.size(); t += 3)
        volume += p(indices_[t]).dot(p(indices_[t + 1]).cross(p(indices_[t + 2])));
      const double u = mass.perMm3 * volume / 6;
      const double r = u * u - mass.target2;
      em += mass.weight * r * r;
      const double dU = wm * mass.weight * 4 * r * u * mass.perMm3 / 6;  // times ∂(6V)/∂p
      for (std::size_t t = 0; t + 2 < indices_.size(); t += 3) {
        const uint32_t a = indices_[t], b = indices_[t + 1], c = indices_[t + 2];
        const Vector3d pa = p(a), pb = p(b), pc = p(c);
        grad.segment<3>(3 * a) += dU * pb.cross(pc);
        grad.segment<3>(3 * b) += dU * pc.cross(pa);
        grad.segment<3>(3 * c) += dU * pa.cross(pb);
      }
    }
    // E_s over ordered pairs = 2 Σ_edges |Δ_i − Δ_j|²; ∂/∂Δ_i = 4(Δ_i − Δ_j) per edge.
    double es = 0;
    for (const auto& [i, j] : f_.edges) {
      const Vector3d d = delta.segment<3>(3 * i) - delta.segment<3>(3 * j);
      es += 2 * d.squaredNorm();
      grad.segment<3>(3 * i) += 4 * lambda_ * d;
      grad.segment<3>(3 * j) -= 4 * lambda_ * d;
    }
    const double e = wm * em + lambda_ * es;
    // LBFGSpp may throw from a failed line search with x at a trial point: keep the best point.
    if (std::isfinite(e) && e < bestEnergy) {
      bestEnergy = e;
      best = delta;
    }
    return e;
  }

  double bestEnergy = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best;

 private:
  const Refiner::Impl& f_;
  const std::vector<double>& x0_;
  const std::vector<uint32_t>& indices_;
  double lambda_;
};

std::vector<Term> landmarkTerms(const Landmark& l) {
  std::vector<Term> t;
  for (std::size_t k = 0; k < l.vertices.size(); ++k) t.push_back({l.vertices[k], l.weights[k]});
  return t;
}

// Rebuilds E_m's segments on `body` (the current iterate): re-cut hulls, re-spread targets.
void buildSegments(const Refiner::Impl& f, const Mesh& body,
                   const std::vector<MeasurementResult>& measured,
                   const std::vector<Request>& requests, const RefineOptions& options,
                   PaperEnergy& energy) {
  energy.clear();
  const MeasurementSet& set = f.measurer.definitions();
  std::map<std::string, const Landmark*> landmarks;
  for (const Landmark& l : set.landmarks) landmarks[l.name] = &l;
  uint32_t lowest = 0;
  for (uint32_t i = 1; i < body.vertexCount(); ++i)
    if (body.positions[3 * i + 1] < body.positions[3 * lowest + 1]) lowest = i;
  const bool norm = options.normalizeSegments;
  for (const Request& r : requests) {
    const MeasurementDefinition& m = set.measurements[r.index];
    const double current = measured[r.index].value;
    const double spread = current > 0 ? r.target / current : 1;
    switch (m.kind) {
      case MeasurementKind::kHeight:
        energy.addSegment(landmarkTerms(*landmarks.at(m.a)), {{lowest, 1.0}}, r.target, norm, true);
        break;
      case MeasurementKind::kEuclidean:
        energy.addSegment(landmarkTerms(*landmarks.at(m.a)), landmarkTerms(*landmarks.at(m.b)),
                          r.target, norm, false);
        break;
      case MeasurementKind::kGeodesic:
        for (std::size_t k = 0; k + 1 < m.path.size(); ++k) {
          const PathPoint &p = m.path[k], &q = m.path[k + 1];
          const double l = (p.on(body) - q.on(body)).norm();
          if (l > 0)
            energy.addSegment({{p.a, 1 - p.t}, {p.b, p.t}}, {{q.a, 1 - q.t}, {q.b, q.t}},
                              spread * l, norm, false);
        }
        break;
      case MeasurementKind::kGirth: {
        const std::vector<geometry::CutPoint> hull =
            hullCutPoints(f.topology, body, measured[r.index].explain);
        for (std::size_t k = 0; k < hull.size(); ++k) {
          const geometry::CutPoint& p = hull[k];
          const geometry::CutPoint& q = hull[(k + 1) % hull.size()];
          const double l = (p.position - q.position).norm();
          if (l > 0)
            energy.addSegment({{p.a, 1 - p.t}, {p.b, p.t}}, {{q.a, 1 - q.t}, {q.b, q.t}},
                              spread * l, norm, false);
        }
        break;
      }
      case MeasurementKind::kVolume: {
        energy.mass.active = true;
        energy.mass.perMm3 = options.massScaleMmPerKg * m.densityKgPerM3 * 1e-9;
        const double u = options.massScaleMmPerKg * r.target;
        energy.mass.target2 = u * u;
        energy.mass.weight = norm ? 1 / (u * u * u * u) : 1;
        break;
      }
    }
  }
}

}  // namespace

SolverOutput refinePaperLbfgs(const Refiner::Impl& impl, const Mesh& start,
                              std::vector<MeasurementResult> startMeasured,
                              const std::vector<Request>& requests, const RefineOptions& options,
                              const Clock& clock) {
  SolverOutput out;
  Timed timed;
  const std::vector<double> x0 = positionsOf(start);
  PaperEnergy energy(impl, x0, start.indices, options.lambda);
  Mesh current = start;
  std::vector<double> values(startMeasured.size());
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = startMeasured[i].value;
  std::vector<MeasurementResult> measured;  // with explain: the hulls of the current iterate
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(x0.size());

  LBFGSpp::LBFGSParam<double> param;
  param.m = 10;
  param.epsilon = 1e-6;
  param.epsilon_rel = 1e-9;
  param.linesearch = LBFGSpp::LBFGS_LINESEARCH_BACKTRACKING_STRONG_WOLFE;
  // Chunks, so the time budget and cancel are checked between them (LBFGSpp has no callback).
  constexpr int kChunk = 100;

  for (int k = 0;; ++k) {
    if (outerLoopDone(k, requests, values, options, clock, out)) break;
    auto explained = timed.measure(impl.measurer, current, false, true);
    if (!explained.isOk()) {
      out.stop = RefineStop::kMeasurementFailed;
      break;
    }
    measured = std::move(explained).value();
    buildSegments(impl, current, measured, requests, options, energy);

    bool stopped = false;
    for (int done = 0; done < options.lbfgsIterations;) {
      param.max_iterations = std::min(kChunk, options.lbfgsIterations - done);
      LBFGSpp::LBFGSSolver<double, LBFGSpp::LineSearchNocedalWright> solver(param);
      energy.bestEnergy = std::numeric_limits<double>::infinity();
      double fx = 0;
      int used = param.max_iterations;
      try {
        used = solver.minimize(energy, delta, fx);
      } catch (const std::exception&) {
        used = 0;  // the line search gave up: keep the best point evaluated
      }
      if (energy.best.size() == delta.size()) delta = energy.best;
      done += param.max_iterations;
      if (used < param.max_iterations) break;  // converged, or could not go further
      if (shouldStop(options, clock, out.stop)) {
        stopped = true;
        break;
      }
    }
    std::vector<double> x(x0.size());
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = x0[i] + delta[i];
    bool finite = true;
    for (double v : x) finite = finite && std::isfinite(v);
    if (!finite) {
      out.stop = RefineStop::kNumericalFailure;
      break;
    }
    Mesh next = withPositions(start, x);
    auto remeasured = timed.measure(impl.measurer, next, false, false);
    if (!remeasured.isOk()) {
      out.stop = RefineStop::kMeasurementFailed;
      break;
    }
    ++out.iterations;
    current = std::move(next);
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = remeasured.value()[i].value;
    if (stopped) {
      out.history.push_back(worstError(requests, values));
      if (out.history.back() <= 1) out.stop = RefineStop::kConverged;
      break;
    }
  }
  out.mesh = std::move(current);
  out.values = std::move(values);
  out.measureMs = timed.measureMs;
  return out;
}

}  // namespace bodyfit::refine_detail
