// The measurement engine (docs/method.md §3): values, analytic gradients and explain geometry for
// heights, straight distances, fixed geodesic paths, plane-cut convex-hull girths and mass.
#include "bodyfit/measure.h"

#include <algorithm>
#include <cmath>

#include "measure/girth.h"

namespace bodyfit {

struct Measurer::Impl {
  // A measurement with its landmark names resolved to indices into set.landmarks.
  struct Resolved {
    int a = -1, b = -1;      // height / euclidean
    girth::Landmarks girth;  // girth
  };
  MeasurementSet set;
  HalfedgeMesh topology;
  std::vector<Resolved> resolved;
  std::vector<bool> arm;  // per vertex
  std::size_t triangleCount = 0;
};

namespace {

using Eigen::Vector3d;
using girth::GradientBuilder;

constexpr double kMm3ToM3 = 1e-9;

}  // namespace

const MeasurementSet& Measurer::definitions() const { return impl_->set; }
std::size_t Measurer::size() const { return impl_->set.measurements.size(); }

int Measurer::indexOf(const std::string& name) const { return impl_->set.measurementIndex(name); }

Result<Measurer> Measurer::create(const Mesh& templateMesh, MeasurementSet set) {
  if (templateMesh.vertexCount() != set.vertexCount)
    return Status(ErrorCode::kInvalidArgument, "measurement definitions are for a " +
                                                   std::to_string(set.vertexCount) +
                                                   "-vertex template, the template has " +
                                                   std::to_string(templateMesh.vertexCount()));
  BODYFIT_ASSIGN_OR_RETURN(HalfedgeMesh topology, HalfedgeMesh::build(templateMesh));
  auto impl = std::make_shared<Impl>();
  for (const MeasurementDefinition& m : set.measurements) {
    Impl::Resolved r;
    r.a = set.landmarkIndex(m.a);
    r.b = set.landmarkIndex(m.b);
    r.girth = girth::resolve(set, m);
    const bool ok = (m.kind == MeasurementKind::kHeight && r.a >= 0) ||
                    (m.kind == MeasurementKind::kEuclidean && r.a >= 0 && r.b >= 0) ||
                    m.kind == MeasurementKind::kGeodesic || m.kind == MeasurementKind::kVolume ||
                    girth::complete(m, r.girth);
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

Status Measurer::checkBody(const Mesh& body) const {
  if (body.vertexCount() != impl_->set.vertexCount || body.triangleCount() != impl_->triangleCount)
    return Status(ErrorCode::kInvalidArgument,
                  "body has " + std::to_string(body.vertexCount()) + " vertices and " +
                      std::to_string(body.triangleCount()) + " triangles; the template has " +
                      std::to_string(impl_->set.vertexCount) + " and " +
                      std::to_string(impl_->triangleCount));
  return validateMeshData(body);
}

// The girth's cut on `body` (girth.h), from the definitions and connectivity the measurer holds.
static Result<girth::Cut> cutGirth(const Measurer::Impl& impl, std::size_t index,
                                   const Mesh& body) {
  return girth::cut(impl.topology, impl.arm, impl.set, impl.set.measurements[index],
                    impl.resolved[index].girth, body);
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
        g.addLandmark(l, Vector3d::UnitY());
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
          g.addLandmark(set.landmarks[r.a], d);
          g.addLandmark(set.landmarks[r.b], -d);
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
        BODYFIT_ASSIGN_OR_RETURN(girth::Cut cut, cutGirth(*impl_, i, body));
        out.value = girth::frozenPerimeter(cut.hull, body, gradients ? &g : nullptr);
        if (explain) {
          for (const geometry::CutPoint& p : cut.hull) out.explain.points.push_back(p.position);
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
  BODYFIT_ASSIGN_OR_RETURN(girth::Cut cut, cutGirth(*impl_, index, frozenOn));
  return girth::frozenPerimeter(cut.hull, body, nullptr);
}

Vector3d landmarkPoint(const Landmark& landmark, const Mesh& body) {
  Vector3d p = Vector3d::Zero();
  for (std::size_t k = 0; k < landmark.vertices.size(); ++k)
    p += landmark.weights[k] * body.vertex(landmark.vertices[k]);
  return p;
}

}  // namespace bodyfit
