// The gate's checks; the triangle–triangle test itself is the core's (bodyfit/self_intersection.h).
#include "population/self_intersection.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "bodyfit/self_intersection.h"

namespace bodyfit::population {
namespace {

using Eigen::Vector3d;

std::vector<Vector3d> positions(const Mesh& mesh) {
  std::vector<Vector3d> p(mesh.vertexCount());
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = mesh.vertex(i);
  return p;
}

}  // namespace

Result<SelfIntersectionChecker> SelfIntersectionChecker::create(const Mesh& templateMesh,
                                                                const MeasurementSet& set) {
  const std::vector<uint32_t>& armVertices = set.armVertices;
  const std::size_t n = templateMesh.vertexCount();
  if (templateMesh.triangleCount() == 0)
    return Status(ErrorCode::kInvalidArgument, "self-intersection: the template has no triangles");
  std::vector<bool> arm(n, false);
  for (uint32_t v : armVertices) {
    if (v >= n)
      return Status(ErrorCode::kInvalidArgument,
                    "self-intersection: arm vertex " + std::to_string(v) + " out of range");
    arm[v] = true;
  }
  SelfIntersectionChecker c;
  const std::vector<Vector3d> p = positions(templateMesh);
  const auto& idx = templateMesh.indices;
  // Vertices on the arm/torso seam (an arm vertex with a non-arm neighbour) are not probed: a ray
  // from there can start on a torso triangle.
  std::vector<bool> seam(n, false);
  c.armTriangle_.assign(templateMesh.triangleCount(), false);
  for (std::size_t f = 0; f < templateMesh.triangleCount(); ++f) {
    const uint32_t* t = &idx[3 * f];
    const Vector3d normal = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
    c.templateNormals_.push_back(normal);
    const int arms = arm[t[0]] + arm[t[1]] + arm[t[2]];
    c.armTriangle_[f] = arms > 0;
    if (arms > 0 && arms < 3)
      for (int k = 0; k < 3; ++k) seam[t[k]] = true;
  }
  double crotchY = std::numeric_limits<double>::infinity();
  for (std::size_t v = 0; v < n; ++v)
    if (std::abs(p[v].x()) < 1e-3) crotchY = std::min(crotchY, p[v].y());
  if (!std::isfinite(crotchY))
    return Status(ErrorCode::kInvalidArgument, "self-intersection: no midline vertices");
  // The head, feet and hands are left out (contactExemptVertices in bodyfit/measure.h says why).
  BODYFIT_ASSIGN_OR_RETURN(const std::vector<bool> ignored,
                           contactExemptVertices(templateMesh, set));
  // The natal cleft: within 40 mm of the midline on the template, behind the crotch, from 30 mm
  // below it up to the back waist. The buttocks touch there; the mesh shows contact as a shallow
  // fold.
  const Landmark* crotch = set.findLandmark("crotch");
  const Landmark* backWaist = set.findLandmark("back_waist");
  if (crotch == nullptr || backWaist == nullptr)
    return Status(ErrorCode::kInvalidArgument,
                  "self-intersection: the measurement set lacks crotch / back_waist");
  const double backWaistY = landmarkPoint(*backWaist, templateMesh).y();
  const double crotchZ = landmarkPoint(*crotch, templateMesh).z();
  constexpr double kCleftHalfWidthMm = 40;  // on the template, whose buttocks do not touch
  c.cleftTriangle_.assign(templateMesh.triangleCount(), false);
  for (std::size_t f = 0; f < templateMesh.triangleCount(); ++f) {
    const Vector3d centroid = (p[idx[3 * f]] + p[idx[3 * f + 1]] + p[idx[3 * f + 2]]) / 3;
    c.cleftTriangle_[f] = std::abs(centroid.x()) < kCleftHalfWidthMm &&
                          centroid.y() > crotchY - 30 && centroid.y() < backWaistY &&
                          centroid.z() < crotchZ;
  }
  c.leftTriangle_.assign(templateMesh.triangleCount(), false);
  for (std::size_t f = 0; f < templateMesh.triangleCount(); ++f)
    c.leftTriangle_[f] = p[idx[3 * f]].x() + p[idx[3 * f + 1]].x() + p[idx[3 * f + 2]].x() > 0;
  c.ignoredTriangle_ = trianglesWithAllVertices(templateMesh, ignored);
  constexpr double kOffMidlineMm = 0.5;
  for (uint32_t v = 0; v < n; ++v) {
    if (arm[v]) {
      if (!seam[v]) c.armProbes_.push_back(v);
    } else if (p[v].x() > kOffMidlineMm && !ignored[v]) {
      c.leftSide_.push_back(v);
    }
  }
  return c;
}

std::size_t SelfIntersectionChecker::intersectingPairs(const Mesh& mesh) {
  return intersectingTrianglePairs(mesh).size();
}

SelfIntersectionReport SelfIntersectionChecker::check(const Mesh& body, bool where) const {
  SelfIntersectionReport report;
  const std::vector<Vector3d> p = positions(body);
  const auto& idx = body.indices;
  const std::size_t triangles = body.triangleCount();
  std::vector<Vector3d> normal(triangles);
  for (std::size_t f = 0; f < triangles; ++f) {
    const uint32_t* t = &idx[3 * f];
    normal[f] = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
    if (!ignoredTriangle_[f] && normal[f].dot(templateNormals_[f]) < 0) {
      ++report.flipped;
      if (where) report.flippedTriangles.push_back(static_cast<uint32_t>(f));
    }
  }
  // Bodies are centred on their (mirror-symmetric) bounding box: the midline is x = 0.
  constexpr double kMidlineToleranceMm = 0.01;
  for (uint32_t v : leftSide_)
    if (p[v].x() < -kMidlineToleranceMm) {
      ++report.midline;
      report.midlineDepthMm = std::max(report.midlineDepthMm, -p[v].x());
      if (where) report.midlineVertices.push_back(v);
    }

  // Arm probes: a 2D grid over (y, z) of the non-arm triangles, rays along ±x.
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const Vector3d& q : p) {
    lo = lo.cwiseMin(q.tail<2>());
    hi = hi.cwiseMax(q.tail<2>());
  }
  const double cell = 20.0;  // mm
  const long nx = static_cast<long>((hi.x() - lo.x()) / cell) + 1;
  const long ny = static_cast<long>((hi.y() - lo.y()) / cell) + 1;
  auto cy = [&](double v) {
    return std::clamp(static_cast<long>((v - lo.x()) / cell), 0L, nx - 1);
  };
  auto cz = [&](double v) {
    return std::clamp(static_cast<long>((v - lo.y()) / cell), 0L, ny - 1);
  };
  std::vector<std::vector<uint32_t>> grid(static_cast<std::size_t>(nx * ny));
  for (std::size_t f = 0; f < triangles; ++f) {
    if (armTriangle_[f]) continue;
    const uint32_t* t = &idx[3 * f];
    double y0 = p[t[0]].y(), y1 = y0, z0 = p[t[0]].z(), z1 = z0;
    for (int k = 1; k < 3; ++k) {
      y0 = std::min(y0, p[t[k]].y()), y1 = std::max(y1, p[t[k]].y());
      z0 = std::min(z0, p[t[k]].z()), z1 = std::max(z1, p[t[k]].z());
    }
    for (long a = cy(y0); a <= cy(y1); ++a)
      for (long b = cz(z0); b <= cz(z1); ++b) grid[b * nx + a].push_back(static_cast<uint32_t>(f));
  }
  for (uint32_t v : armProbes_) {
    const Vector3d& o = p[v];
    const Vector3d d(o.x() >= 0 ? 1.0 : -1.0, 0, 0);  // away from the midline
    double best = std::numeric_limits<double>::infinity();
    long bestFace = -1;
    for (uint32_t f : grid[cz(o.z()) * nx + cy(o.y())]) {
      const uint32_t* t = &idx[3 * f];
      const double s = rayTriangle(o, d, 1e5, p[t[0]], p[t[1]], p[t[2]]);
      if (s > 1e-6 && s < best) best = s, bestFace = f;
    }
    if (bestFace >= 0 && normal[bestFace].dot(d) > 0) {
      ++report.armInside;
      if (where) report.armInsideVertices.push_back(v);
    }
  }
  std::vector<std::pair<uint32_t, uint32_t>> pairs =
      intersectingTrianglePairs(body, &ignoredTriangle_);
  report.intersecting = pairs.size();
  auto centroidX = [&](uint32_t f) {
    return p[idx[3 * f]].x() + p[idx[3 * f + 1]].x() + p[idx[3 * f + 2]].x();
  };
  for (const auto& [a, b] : pairs) report.sameSidePairs += (centroidX(a) > 0) == (centroidX(b) > 0);
  if (where) report.pairs = std::move(pairs);
  return report;
}

}  // namespace bodyfit::population
