// One girth: its plane, its cut and hull, and its frozen-cut and moving-cut gradients (girth.h).
#include "measure/girth.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

namespace bodyfit::girth {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using geometry::CutLoop;
using geometry::CutPoint;
using geometry::Plane;

// Distance from point `p` (on the plane) to a loop: 0 inside its polygon, else to its segments.
double distanceToLoop(const CutLoop& loop, const Vector3d& p, const Vector3d& u,
                      const Vector3d& v) {
  const Vector2d q(p.dot(u), p.dot(v));
  bool inside = false;
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = loop.points.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vector3d& a3 = loop.points[i].position;
    const Vector3d& b3 = loop.points[(i + 1) % n].position;
    const Vector2d a(a3.dot(u), a3.dot(v)), b(b3.dot(u), b3.dot(v));
    if (loop.closed && ((a.y() > q.y()) != (b.y() > q.y())) &&
        q.x() < a.x() + (q.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y()))
      inside = !inside;
    const Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double s = len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + s * ab - q).norm());
  }
  return inside ? 0.0 : best;
}

struct PositionHash {
  std::size_t operator()(const Vector3d& p) const {
    uint64_t h = 1469598103934665603ull;
    for (int c = 0; c < 3; ++c) {
      uint64_t bits = 0;
      const double v = p[c] == 0 ? 0.0 : p[c];  // +0 and −0 alike
      std::memcpy(&bits, &v, sizeof bits);
      h = (h ^ bits) * 1099511628211ull;
    }
    return static_cast<std::size_t>(h);
  }
};

}  // namespace

void GradientBuilder::addLandmark(const Landmark& l, const Vector3d& d) {
  for (std::size_t k = 0; k < l.vertices.size(); ++k) add(l.vertices[k], l.weights[k] * d);
}

SparseGradient GradientBuilder::finish() {
  SparseGradient g;
  std::sort(entries_.begin(), entries_.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  for (const auto& [v, d] : entries_) {
    if (!g.vertices.empty() && g.vertices.back() == v) {
      g.d.back() += d;
    } else {
      g.vertices.push_back(v);
      g.d.push_back(d);
    }
  }
  return g;
}

Landmarks resolve(const MeasurementSet& set, const MeasurementDefinition& m) {
  Landmarks l;
  l.origin = set.landmarkIndex(m.plane.origin);
  l.axisFrom = set.landmarkIndex(m.plane.axisFrom);
  l.axisTo = set.landmarkIndex(m.plane.axisTo);
  l.through = set.landmarkIndex(m.plane.through);
  l.reference = set.landmarkIndex(m.reference);
  return l;
}

bool complete(const MeasurementDefinition& m, const Landmarks& l) {
  return m.kind == MeasurementKind::kGirth && l.origin >= 0 && l.reference >= 0 &&
         (m.plane.normal != GirthPlane::Normal::kAxis || (l.axisFrom >= 0 && l.axisTo >= 0)) &&
         (m.plane.normal != GirthPlane::Normal::kThrough || l.through >= 0);
}

Plane placePlane(const MeasurementSet& set, const MeasurementDefinition& m, const Landmarks& l,
                 const Mesh& body) {
  Plane plane;
  plane.origin = landmarkPoint(set.landmarks[l.origin], body);
  switch (m.plane.normal) {
    case GirthPlane::Normal::kVertical: {
      const double tilt = m.plane.tiltDegrees * M_PI / 180;
      // The normal leans forward (towards +z) by `tilt`: the plane rises towards the back, normal
      // to the forward-leaning neck (docs/population.md §2, the neck plane).
      plane.normal = Vector3d(0, std::cos(tilt), std::sin(tilt));
      break;
    }
    case GirthPlane::Normal::kAxis:
      plane.normal = (landmarkPoint(set.landmarks[l.axisTo], body) -
                      landmarkPoint(set.landmarks[l.axisFrom], body))
                         .normalized();
      break;
    case GirthPlane::Normal::kThrough: {
      const Vector3d along = landmarkPoint(set.landmarks[l.through], body) - plane.origin;
      plane.normal = Vector3d::UnitX().cross(along).normalized();
      if (plane.normal.y() < 0) plane.normal = -plane.normal;
      break;
    }
  }
  plane.origin += m.plane.offsetMm * plane.normal;
  return plane;
}

// Cuts, picks the loop, drops arm points if asked, and takes the hull.
Result<Cut> cut(const HalfedgeMesh& topology, const std::vector<bool>& arm,
                const MeasurementSet& set, const MeasurementDefinition& m, const Landmarks& l,
                const Mesh& body) {
  Cut cut;
  cut.plane = placePlane(set, m, l, body);
  if (!cut.plane.normal.allFinite())
    return Status(ErrorCode::kNoIntersection,
                  "girth '" + m.name + "': its plane is undefined (landmarks coincide)");
  std::vector<CutLoop> loops = geometry::cutLoops(topology, body, cut.plane);
  loops.erase(std::remove_if(loops.begin(), loops.end(),
                             [](const CutLoop& loop) { return loop.points.size() < 3; }),
              loops.end());
  if (loops.empty())
    return Status(ErrorCode::kNoIntersection, "girth '" + m.name + "': the plane misses the body");
  Vector3d u, v;
  geometry::planeBasis(cut.plane.normal, u, v);
  std::vector<CutPoint> points;
  if (m.allLoops) {
    for (const CutLoop& loop : loops)
      points.insert(points.end(), loop.points.begin(), loop.points.end());
  } else {
    const Vector3d ref = landmarkPoint(set.landmarks[l.reference], body);
    const Vector3d onPlane = ref - cut.plane.signedDistance(ref) * cut.plane.normal;
    std::size_t best = 0;
    double bestDistance = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < loops.size(); ++i) {
      const double d = distanceToLoop(loops[i], onPlane, u, v);
      if (d < bestDistance) bestDistance = d, best = i;
    }
    points = std::move(loops[best].points);
  }
  if (m.keep != MeasurementDefinition::Keep::kAll) {
    std::vector<CutPoint> kept;
    for (const CutPoint& p : points) {
      const bool onArm = arm[p.a] || arm[p.b];
      if ((m.keep == MeasurementDefinition::Keep::kTorso && !onArm) ||
          (m.keep == MeasurementDefinition::Keep::kArm && onArm) ||
          (m.keep == MeasurementDefinition::Keep::kLeft && p.position.x() >= 0))
        kept.push_back(p);
    }
    if (kept.size() >= 3) points = std::move(kept);
  }
  std::vector<Vector2d> flat;
  flat.reserve(points.size());
  for (const CutPoint& p : points) flat.emplace_back(p.position.dot(u), p.position.dot(v));
  for (uint32_t i : geometry::convexHull(flat)) cut.hull.push_back(points[i]);
  if (cut.hull.size() < 3)
    return Status(ErrorCode::kNoIntersection, "girth '" + m.name + "': the cut is degenerate");
  return cut;
}

double frozenPerimeter(const std::vector<CutPoint>& hull, const Mesh& body, GradientBuilder* g) {
  const std::size_t n = hull.size();
  std::vector<Vector3d> q(n);
  for (std::size_t i = 0; i < n; ++i)
    q[i] = (1 - hull[i].t) * body.vertex(hull[i].a) + hull[i].t * body.vertex(hull[i].b);
  double length = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j = (i + 1) % n;
    const Vector3d e = q[i] - q[j];
    const double len = e.norm();
    length += len;
    if (g && len > 0) {
      const Vector3d d = e / len;  // ∂len/∂q_i; −d for q_j
      g->add(hull[i].a, (1 - hull[i].t) * d);
      g->add(hull[i].b, hull[i].t * d);
      g->add(hull[j].a, -(1 - hull[j].t) * d);
      g->add(hull[j].b, -hull[j].t * d);
    }
  }
  return length;
}

Result<std::vector<CutPoint>> hullOf(const HalfedgeMesh& topology, const Mesh& body,
                                     const MeasurementExplain& explain) {
  Plane plane;
  plane.origin = explain.planeOrigin;
  plane.normal = explain.planeNormal;
  // The hull points are cut points of this plane: find their edges and t.
  std::unordered_map<Vector3d, CutPoint, PositionHash> points;
  for (const CutLoop& loop : geometry::cutLoops(topology, body, plane))
    for (const CutPoint& p : loop.points) points.emplace(p.position, p);
  std::vector<CutPoint> hull;
  hull.reserve(explain.points.size());
  for (const Vector3d& q : explain.points) {
    auto it = points.find(q);
    if (it == points.end())
      return Status(ErrorCode::kInvalidArgument, "a hull point is not on the cut");
    hull.push_back(it->second);
  }
  return hull;
}

// Girth L = Σ |q_i − q_{i+1}| over the hull points q = (1 − t) p_a + t p_b, t = n·(o − p_a) /
// n·(p_b − p_a). With g_i = ∂L/∂q_i, e = p_b − p_a, D = n·e, s = g_i·e:
//   ∂L/∂p_a = (1 − t) g_i − s (1 − t)/D n,  ∂L/∂p_b = t g_i − s t/D n,
//   ∂L/∂o = s/D n,  ∂L/∂n = s/D (o − q_i),
// then o = origin landmark + offset·n and n from its landmarks (vertical: constant; axis:
// (to − from)/|to − from|; through: ±(x̂ × (through − origin))/|…|). The (1 − t) g_i and t g_i
// terms are the frozen cut's.
SparseGradient movingCutGradient(const MeasurementSet& set, const MeasurementDefinition& m,
                                 const Landmarks& l, const Mesh& body, const Plane& plane,
                                 const std::vector<CutPoint>& hull) {
  const Landmark& origin = set.landmarks[l.origin];
  const Vector3d& n = plane.normal;
  const Vector3d& o = plane.origin;
  GradientBuilder g;
  Vector3d dO = Vector3d::Zero(), dN = Vector3d::Zero();
  const std::size_t count = hull.size();
  for (std::size_t i = 0; i < count; ++i) {
    const CutPoint& p = hull[i];
    Vector3d gi = Vector3d::Zero();
    for (const std::size_t j : {(i + count - 1) % count, (i + 1) % count}) {
      const Vector3d e = p.position - hull[j].position;
      const double len = e.norm();
      if (len > 0) gi += e / len;
    }
    const Vector3d e = body.vertex(p.b) - body.vertex(p.a);
    const double D = n.dot(e);
    if (std::abs(D) < 1e-12) {  // edge in the plane: t is undefined, keep the frozen part
      g.add(p.a, (1 - p.t) * gi);
      g.add(p.b, p.t * gi);
      continue;
    }
    const double s = gi.dot(e);
    g.add(p.a, (1 - p.t) * gi - s * (1 - p.t) / D * n);
    g.add(p.b, p.t * gi - s * p.t / D * n);
    dO += s / D * n;
    dN += s / D * (o - p.position);
  }
  // o = origin landmark + offset · n.
  g.addLandmark(origin, dO);
  dN += m.plane.offsetMm * dO;
  switch (m.plane.normal) {
    case GirthPlane::Normal::kVertical:
      break;
    case GirthPlane::Normal::kAxis: {
      const Landmark& from = set.landmarks[l.axisFrom];
      const Landmark& to = set.landmarks[l.axisTo];
      const Vector3d d = landmarkPoint(to, body) - landmarkPoint(from, body);
      const Vector3d dd = (dN - n * n.dot(dN)) / d.norm();
      g.addLandmark(to, dd);
      g.addLandmark(from, -dd);
      break;
    }
    case GirthPlane::Normal::kThrough: {
      const Landmark& through = set.landmarks[l.through];
      const Vector3d along = landmarkPoint(through, body) - landmarkPoint(origin, body);
      const Vector3d c = Vector3d::UnitX().cross(along);
      const double sigma = c.y() < 0 ? -1.0 : 1.0;  // n = σ c / |c|
      const Vector3d dc = sigma * (dN - n * n.dot(dN)) / c.norm();
      const Vector3d dAlong = dc.cross(Vector3d::UnitX());
      g.addLandmark(through, dAlong);
      g.addLandmark(origin, -dAlong);
      break;
    }
  }
  return g.finish();
}

}  // namespace bodyfit::girth
