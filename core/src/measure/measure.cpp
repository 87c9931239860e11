// The measurement engine (docs/method.md §3): values, analytic gradients and explain geometry for
// heights, straight distances, fixed geodesic paths, plane-cut convex-hull girths and mass.
#include "bodyfit/measure.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "geometry/plane_cut.h"

namespace bodyfit {

struct Measurer::Impl {
  // A measurement with its landmark names resolved to indices into set.landmarks.
  struct Resolved {
    int a = -1, b = -1;  // height / euclidean
    int origin = -1, axisFrom = -1, axisTo = -1, through = -1, reference = -1;  // girth
  };
  MeasurementSet set;
  HalfedgeMesh topology;
  std::vector<Resolved> resolved;
  std::vector<bool> arm;  // per vertex
  std::size_t triangleCount = 0;
};

namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using geometry::CutLoop;
using geometry::CutPoint;
using geometry::Plane;

constexpr double kMm3ToM3 = 1e-9;

// Accumulates ∂m/∂p_v; merges duplicates when finished.
class GradientBuilder {
 public:
  explicit GradientBuilder(bool enabled) : enabled_(enabled) {}
  void add(uint32_t v, const Vector3d& d) {
    if (enabled_) entries_.emplace_back(v, d);
  }
  SparseGradient finish() {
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

 private:
  bool enabled_;
  std::vector<std::pair<uint32_t, Vector3d>> entries_;
};

void addLandmarkGradient(const Landmark& l, const Vector3d& d, GradientBuilder& g) {
  for (std::size_t k = 0; k < l.vertices.size(); ++k) g.add(l.vertices[k], l.weights[k] * d);
}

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

}  // namespace

const MeasurementSet& Measurer::definitions() const { return impl_->set; }
std::size_t Measurer::size() const { return impl_->set.measurements.size(); }

int Measurer::indexOf(const std::string& name) const {
  const auto& ms = impl_->set.measurements;
  for (std::size_t i = 0; i < ms.size(); ++i)
    if (ms[i].name == name) return static_cast<int>(i);
  return -1;
}

Result<Measurer> Measurer::create(const Mesh& templateMesh, MeasurementSet set) {
  if (templateMesh.vertexCount() != set.vertexCount)
    return Status(ErrorCode::kInvalidArgument, "measurement definitions are for a " +
                                                   std::to_string(set.vertexCount) +
                                                   "-vertex template, the template has " +
                                                   std::to_string(templateMesh.vertexCount()));
  BODYFIT_ASSIGN_OR_RETURN(HalfedgeMesh topology, HalfedgeMesh::build(templateMesh));
  auto impl = std::make_shared<Impl>();
  std::map<std::string, int> index;
  for (std::size_t i = 0; i < set.landmarks.size(); ++i)
    index[set.landmarks[i].name] = static_cast<int>(i);
  auto find = [&](const std::string& name) {
    auto it = index.find(name);
    return it == index.end() ? -1 : it->second;
  };
  for (const MeasurementDefinition& m : set.measurements) {
    Impl::Resolved r;
    r.a = find(m.a);
    r.b = find(m.b);
    r.origin = find(m.plane.origin);
    r.axisFrom = find(m.plane.axisFrom);
    r.axisTo = find(m.plane.axisTo);
    r.through = find(m.plane.through);
    r.reference = find(m.reference);
    const bool ok =
        (m.kind == MeasurementKind::kHeight && r.a >= 0) ||
        (m.kind == MeasurementKind::kEuclidean && r.a >= 0 && r.b >= 0) ||
        m.kind == MeasurementKind::kGeodesic || m.kind == MeasurementKind::kVolume ||
        (m.kind == MeasurementKind::kGirth && r.origin >= 0 && r.reference >= 0 &&
         (m.plane.normal != GirthPlane::Normal::kAxis || (r.axisFrom >= 0 && r.axisTo >= 0)) &&
         (m.plane.normal != GirthPlane::Normal::kThrough || r.through >= 0));
    if (!ok)
      return Status(ErrorCode::kModelFormat,
                    "measurement '" + m.name + "' refers to a landmark that is not defined");
    for (const PathPoint& p : m.path)
      if (p.a >= set.vertexCount || p.b >= set.vertexCount)
        return Status(ErrorCode::kModelFormat, "geodesic '" + m.name + "' vertex out of range");
    impl->resolved.push_back(r);
  }
  impl->arm.assign(set.vertexCount, false);
  for (uint32_t v : set.armVertices)
    if (v < set.vertexCount) impl->arm[v] = true;
  impl->triangleCount = templateMesh.triangleCount();
  impl->topology = std::move(topology);
  impl->set = std::move(set);
  return Measurer(std::move(impl));
}

namespace {

struct GirthCut {
  Plane plane;
  std::vector<CutPoint> hull;  // in hull order
};

}  // namespace

// The plane of a girth on this body, from its landmarks.
static Plane girthPlane(const MeasurementSet& set, const MeasurementDefinition& m,
                        const Measurer::Impl& impl, std::size_t index, const Mesh& body) {
  const auto& r = impl.resolved[index];
  Plane plane;
  plane.origin = landmarkPoint(set.landmarks[r.origin], body);
  switch (m.plane.normal) {
    case GirthPlane::Normal::kVertical: {
      const double tilt = m.plane.tiltDegrees * M_PI / 180;
      // The normal leans forward (towards +z) by `tilt`: the plane rises towards the back, normal
      // to the forward-leaning neck (docs/population.md §2, the neck plane).
      plane.normal = Vector3d(0, std::cos(tilt), std::sin(tilt));
      break;
    }
    case GirthPlane::Normal::kAxis:
      plane.normal = (landmarkPoint(set.landmarks[r.axisTo], body) -
                      landmarkPoint(set.landmarks[r.axisFrom], body))
                         .normalized();
      break;
    case GirthPlane::Normal::kThrough: {
      const Vector3d along = landmarkPoint(set.landmarks[r.through], body) - plane.origin;
      plane.normal = Vector3d::UnitX().cross(along).normalized();
      if (plane.normal.y() < 0) plane.normal = -plane.normal;
      break;
    }
  }
  plane.origin += m.plane.offsetMm * plane.normal;
  return plane;
}

Status Measurer::checkBody(const Mesh& body) const {
  if (body.vertexCount() != impl_->set.vertexCount || body.triangleCount() != impl_->triangleCount)
    return Status(ErrorCode::kInvalidArgument,
                  "body has " + std::to_string(body.vertexCount()) + " vertices and " +
                      std::to_string(body.triangleCount()) + " triangles; the template has " +
                      std::to_string(impl_->set.vertexCount) + " and " +
                      std::to_string(impl_->triangleCount));
  return validateMeshData(body);
}

// Cuts, picks the loop, drops arm points if asked, and takes the hull.
static Result<GirthCut> cutGirth(const Measurer::Impl& impl, std::size_t index, const Mesh& body) {
  const MeasurementSet& set = impl.set;
  const MeasurementDefinition& m = set.measurements[index];
  GirthCut cut;
  cut.plane = girthPlane(set, m, impl, index, body);
  if (!cut.plane.normal.allFinite())
    return Status(ErrorCode::kNoIntersection,
                  "girth '" + m.name + "': its plane is undefined (landmarks coincide)");
  std::vector<CutLoop> loops = geometry::cutLoops(impl.topology, body, cut.plane);
  loops.erase(std::remove_if(loops.begin(), loops.end(),
                             [](const CutLoop& l) { return l.points.size() < 3; }),
              loops.end());
  if (loops.empty())
    return Status(ErrorCode::kNoIntersection, "girth '" + m.name + "': the plane misses the body");
  Vector3d u, v;
  geometry::planeBasis(cut.plane.normal, u, v);
  std::vector<CutPoint> points;
  if (m.allLoops) {
    for (const CutLoop& l : loops) points.insert(points.end(), l.points.begin(), l.points.end());
  } else {
    const Vector3d ref = landmarkPoint(set.landmarks[impl.resolved[index].reference], body);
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
      const bool onArm = impl.arm[p.a] || impl.arm[p.b];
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

// Perimeter of hull points moved with `body`'s vertices at fixed t, and its gradient.
static double frozenPerimeter(const std::vector<CutPoint>& hull, const Mesh& body,
                              GradientBuilder* g) {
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

Result<std::vector<MeasurementResult>> Measurer::measureDetailed(const Mesh& body, bool gradients,
                                                                 bool explain) const {
  BODYFIT_RETURN_IF_ERROR(checkBody(body));
  const MeasurementSet& set = impl_->set;
  // The floor is the lowest vertex of the body; heights are measured from it.
  uint32_t lowest = 0;
  for (uint32_t i = 1; i < body.vertexCount(); ++i)
    if (body.positions[3 * i + 1] < body.positions[3 * lowest + 1]) lowest = i;
  const double floorY = body.positions[3 * lowest + 1];

  std::vector<MeasurementResult> results(set.measurements.size());
  for (std::size_t i = 0; i < set.measurements.size(); ++i) {
    const MeasurementDefinition& m = set.measurements[i];
    const Impl::Resolved& r = impl_->resolved[i];
    MeasurementResult& out = results[i];
    GradientBuilder g(gradients);
    switch (m.kind) {
      case MeasurementKind::kHeight: {
        const Landmark& l = set.landmarks[r.a];
        const Vector3d p = landmarkPoint(l, body);
        out.value = p.y() - floorY;
        addLandmarkGradient(l, Vector3d::UnitY(), g);
        g.add(lowest, -Vector3d::UnitY());
        if (explain) out.explain.points = {p, Vector3d(p.x(), floorY, p.z())};
        break;
      }
      case MeasurementKind::kEuclidean: {
        const Vector3d a = landmarkPoint(set.landmarks[r.a], body);
        const Vector3d b = landmarkPoint(set.landmarks[r.b], body);
        out.value = (a - b).norm();
        if (out.value > 0) {
          const Vector3d d = (a - b) / out.value;
          addLandmarkGradient(set.landmarks[r.a], d, g);
          addLandmarkGradient(set.landmarks[r.b], -d, g);
        }
        if (explain) out.explain.points = {a, b};
        break;
      }
      case MeasurementKind::kGeodesic: {
        // Edge points keep their t, as girth cuts do: the same path moved with the vertices.
        auto add = [&g](const PathPoint& p, const Vector3d& d) {
          g.add(p.a, (1 - p.t) * d);
          if (!p.isVertex()) g.add(p.b, p.t * d);
        };
        for (std::size_t k = 0; k + 1 < m.path.size(); ++k) {
          const Vector3d e = m.path[k].on(body) - m.path[k + 1].on(body);
          const double len = e.norm();
          out.value += len;
          if (len > 0) {
            add(m.path[k], e / len);
            add(m.path[k + 1], -e / len);
          }
        }
        if (explain)
          for (const PathPoint& p : m.path) out.explain.points.push_back(p.on(body));
        break;
      }
      case MeasurementKind::kGirth: {
        BODYFIT_ASSIGN_OR_RETURN(GirthCut cut, cutGirth(*impl_, i, body));
        out.value = frozenPerimeter(cut.hull, body, gradients ? &g : nullptr);
        if (explain) {
          for (const CutPoint& p : cut.hull) out.explain.points.push_back(p.position);
          out.explain.planeOrigin = cut.plane.origin;
          out.explain.planeNormal = cut.plane.normal;
        }
        break;
      }
      case MeasurementKind::kVolume: {
        const double scale = m.densityKgPerM3 * kMm3ToM3;
        out.value = signedVolume(body) * scale;
        if (gradients) {
          // Every vertex moves the volume: accumulate densely, not through the sparse builder.
          std::vector<Vector3d> dense(body.vertexCount(), Vector3d::Zero());
          for (std::size_t f = 0; f < body.triangleCount(); ++f) {
            const uint32_t* t = &body.indices[3 * f];
            const Vector3d a = body.vertex(t[0]), b = body.vertex(t[1]), c = body.vertex(t[2]);
            // ∂(a·(b×c))/∂a = b×c, and cyclically; volume = Σ / 6.
            dense[t[0]] += b.cross(c);
            dense[t[1]] += c.cross(a);
            dense[t[2]] += a.cross(b);
          }
          for (uint32_t v = 0; v < body.vertexCount(); ++v) {
            out.gradient.vertices.push_back(v);
            out.gradient.d.push_back(scale / 6 * dense[v]);
          }
        }
        break;
      }
    }
    if (gradients && m.kind != MeasurementKind::kVolume) out.gradient = g.finish();
  }
  return results;
}

Result<std::vector<double>> Measurer::measure(const Mesh& body) const {
  BODYFIT_ASSIGN_OR_RETURN(std::vector<MeasurementResult> detailed,
                           measureDetailed(body, false, false));
  std::vector<double> values;
  values.reserve(detailed.size());
  for (const MeasurementResult& r : detailed) values.push_back(r.value);
  return values;
}

Result<double> Measurer::frozenGirth(const Mesh& frozenOn, const Mesh& body, int index) const {
  if (index < 0 || static_cast<std::size_t>(index) >= size() ||
      impl_->set.measurements[index].kind != MeasurementKind::kGirth)
    return Status(ErrorCode::kInvalidArgument, "frozenGirth needs the index of a girth");
  BODYFIT_RETURN_IF_ERROR(checkBody(frozenOn));
  BODYFIT_RETURN_IF_ERROR(checkBody(body));
  BODYFIT_ASSIGN_OR_RETURN(GirthCut cut, cutGirth(*impl_, index, frozenOn));
  return frozenPerimeter(cut.hull, body, nullptr);
}

Vector3d landmarkPoint(const Landmark& landmark, const Mesh& body) {
  Vector3d p = Vector3d::Zero();
  for (std::size_t k = 0; k < landmark.vertices.size(); ++k)
    p += landmark.weights[k] * body.vertex(landmark.vertices[k]);
  return p;
}

}  // namespace bodyfit
