// Girth geometry for stage 2: the engine's hull as cut edges (the paper's segment energy needs
// them), and the derivative of a re-cut girth, which the engine's gradient is not.
//
// The engine's girth gradient holds the cut fixed: the edges, their parameters t and the hull
// order (docs/method.md §3), so its q points leave the plane when vertices move across it, and the
// plane itself does not follow the landmarks that place it (origin; limb axis; the second point
// of the head and neck planes). The girth the engine reports after a re-cut does both. With the
// hull membership still frozen, each hull point slides along its edge e = p_b − p_a to stay on
// the moving plane n·(q − o') = 0:
//   δq = δq_frozen + e (n·δo' − δn·(q − o') − n·δq_frozen) / (n·e)
// and with g_i = ∂P/∂q_i of the perimeter P = Σ |q_i − q_{i+1}| and c_i = g_i·e_i / (n·e_i):
//   δP = Σ (g_i − c_i n)·δq_frozen,i + C n·δo − R·δn,   C = Σ c_i,  R = Σ c_i (q_i − o')
// (δn ⊥ n, so the plane offset drops out); δn follows from the landmarks defining the normal.
// Central differences agree within 3 % (refine_test.cpp). Used in Gauss–Newton it converged worse
// than the engine's gradient (docs/stage2.md): c_i is large on edges nearly parallel to the plane
// and C rewards moving the landmark to where the body is wider, so the least-energy step games
// the cut instead of reshaping the body. RefineOptions::linearisePlanes keeps it for comparison.
#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "fit/refine_internal.h"

namespace bodyfit::refine_detail {
namespace {

using Eigen::Vector3d;

const Landmark* findLandmark(const MeasurementSet& set, const std::string& name) {
  for (const Landmark& l : set.landmarks)
    if (l.name == name) return &l;
  return nullptr;
}

void addLandmark(const Landmark& l, const Vector3d& d, SparseGradient& g) {
  for (std::size_t k = 0; k < l.vertices.size(); ++k) {
    g.vertices.push_back(l.vertices[k]);
    g.d.push_back(l.weights[k] * d);
  }
}

// The landmarks that place a girth's plane.
struct PlaneLandmarks {
  const Landmark* origin = nullptr;
  const Landmark* axisFrom = nullptr;
  const Landmark* axisTo = nullptr;
  const Landmark* through = nullptr;
};

bool planeLandmarks(const MeasurementSet& set, const MeasurementDefinition& m, PlaneLandmarks& l) {
  l.origin = findLandmark(set, m.plane.origin);
  if (!l.origin) return false;
  switch (m.plane.normal) {
    case GirthPlane::Normal::kVertical:
      return true;
    case GirthPlane::Normal::kAxis:
      l.axisFrom = findLandmark(set, m.plane.axisFrom);
      l.axisTo = findLandmark(set, m.plane.axisTo);
      return l.axisFrom && l.axisTo;
    case GirthPlane::Normal::kThrough:
      l.through = findLandmark(set, m.plane.through);
      return l.through != nullptr;
  }
  return false;
}

// Intersection parameter of edge (a, b) with the plane: q = (1 − t)p_a + t p_b.
double edgeParameter(const geometry::Plane& plane, const Vector3d& pa, const Vector3d& pb) {
  const double da = plane.signedDistance(pa), db = plane.signedDistance(pb);
  return da == db ? 0.0 : da / (da - db);
}

}  // namespace

bool girthPlaneOf(const MeasurementSet& set, const MeasurementDefinition& m, const Mesh& body,
                  geometry::Plane& plane) {
  PlaneLandmarks l;
  if (m.kind != MeasurementKind::kGirth || !planeLandmarks(set, m, l)) return false;
  plane.origin = landmarkPoint(*l.origin, body);
  switch (m.plane.normal) {
    case GirthPlane::Normal::kVertical: {
      const double tilt = m.plane.tiltDegrees * M_PI / 180;
      plane.normal = Vector3d(0, std::cos(tilt), std::sin(tilt));
      break;
    }
    case GirthPlane::Normal::kAxis:
      plane.normal =
          (landmarkPoint(*l.axisTo, body) - landmarkPoint(*l.axisFrom, body)).normalized();
      break;
    case GirthPlane::Normal::kThrough: {
      const Vector3d along = landmarkPoint(*l.through, body) - plane.origin;
      plane.normal = Vector3d::UnitX().cross(along).normalized();
      if (plane.normal.y() < 0) plane.normal = -plane.normal;
      break;
    }
  }
  plane.origin += m.plane.offsetMm * plane.normal;
  return plane.normal.allFinite();
}

std::vector<geometry::CutPoint> hullCutPoints(const HalfedgeMesh& topology, const Mesh& body,
                                              const MeasurementExplain& explain) {
  geometry::Plane plane;
  plane.origin = explain.planeOrigin;
  plane.normal = explain.planeNormal;
  std::vector<geometry::CutPoint> all;
  for (geometry::CutLoop& loop : geometry::cutLoops(topology, body, plane))
    all.insert(all.end(), loop.points.begin(), loop.points.end());
  std::vector<geometry::CutPoint> hull;
  if (all.empty()) return hull;
  for (const Vector3d& q : explain.points) {
    std::size_t best = 0;
    double bestDistance = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < all.size(); ++i) {
      const double d = (all[i].position - q).squaredNorm();
      if (d < bestDistance) bestDistance = d, best = i;
    }
    hull.push_back(all[best]);
  }
  return hull;
}

bool addPlaneMotion(const MeasurementSet& set, const MeasurementDefinition& m, const Mesh& body,
                    const std::vector<geometry::CutPoint>& hull, SparseGradient& g) {
  PlaneLandmarks l;
  geometry::Plane plane;
  if (hull.size() < 3 || !planeLandmarks(set, m, l) || !girthPlaneOf(set, m, body, plane))
    return false;
  const Vector3d& n = plane.normal;
  const std::size_t h = hull.size();
  std::vector<Vector3d> q(h), e(h);
  for (std::size_t i = 0; i < h; ++i) {
    const Vector3d pa = body.vertex(hull[i].a), pb = body.vertex(hull[i].b);
    q[i] = (1 - hull[i].t) * pa + hull[i].t * pb;
    e[i] = pb - pa;
  }
  double C = 0;
  Vector3d R = Vector3d::Zero();
  for (std::size_t i = 0; i < h; ++i) {
    const Vector3d toNext = q[i] - q[(i + 1) % h], fromPrev = q[(i + h - 1) % h] - q[i];
    Vector3d gi = Vector3d::Zero();
    if (toNext.norm() > 0) gi += toNext.normalized();
    if (fromPrev.norm() > 0) gi -= fromPrev.normalized();
    const double ne = n.dot(e[i]);
    // An edge (nearly) in the plane: the point would slide without bound; leave it out.
    if (std::abs(ne) <= 1e-9 * e[i].norm()) continue;
    const double c = gi.dot(e[i]) / ne;
    C += c;
    R += c * (q[i] - plane.origin);
    // The slide of q_i along its edge when its own vertices move off the plane (the engine holds
    // t, so its q leaves the plane instead; the re-cut one does not).
    g.vertices.push_back(hull[i].a);
    g.d.push_back(-(1 - hull[i].t) * c * n);
    g.vertices.push_back(hull[i].b);
    g.d.push_back(-hull[i].t * c * n);
  }
  addLandmark(*l.origin, C * n, g);
  const Vector3d perp = R - n.dot(R) * n;  // δn ⊥ n: only R's in-plane part acts
  switch (m.plane.normal) {
    case GirthPlane::Normal::kVertical:
      break;
    case GirthPlane::Normal::kAxis: {
      // n = (to − from)/|to − from|: δn = (I − nnᵀ)(δto − δfrom)/|to − from|.
      const double len = (landmarkPoint(*l.axisTo, body) - landmarkPoint(*l.axisFrom, body)).norm();
      addLandmark(*l.axisTo, -perp / len, g);
      addLandmark(*l.axisFrom, perp / len, g);
      break;
    }
    case GirthPlane::Normal::kThrough: {
      // n = s·(x̂ × a)/|x̂ × a|, a = through − origin, s = ±1 keeping n upwards:
      // δn = s (I − nnᵀ)(x̂ × δa)/|x̂ × a|, and −R·δn = δa · (−s (R⊥ × x̂)/|x̂ × a|).
      const Vector3d a = landmarkPoint(*l.through, body) - landmarkPoint(*l.origin, body);
      const Vector3d cross = Vector3d::UnitX().cross(a);
      const double s = cross.y() < 0 ? -1.0 : 1.0;
      const Vector3d da = -s * perp.cross(Vector3d::UnitX()) / cross.norm();
      addLandmark(*l.through, da, g);
      addLandmark(*l.origin, -da, g);
      break;
    }
  }
  return true;
}

double planeFollowingPerimeter(const MeasurementSet& set, const MeasurementDefinition& m,
                               const Mesh& body, const std::vector<geometry::CutPoint>& hull) {
  geometry::Plane plane;
  if (!girthPlaneOf(set, m, body, plane)) return std::numeric_limits<double>::quiet_NaN();
  std::vector<Vector3d> q;
  for (const geometry::CutPoint& c : hull) {
    const Vector3d pa = body.vertex(c.a), pb = body.vertex(c.b);
    const double t = edgeParameter(plane, pa, pb);
    q.push_back((1 - t) * pa + t * pb);
  }
  return geometry::closedPolylineLength(q);
}

}  // namespace bodyfit::refine_detail
