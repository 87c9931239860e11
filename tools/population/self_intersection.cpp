// Segment–triangle test: Möller & Trumbore, "Fast, minimum storage ray-triangle intersection",
// JGT 2(1), 1997. Two non-coplanar triangles intersect iff an edge of one crosses the other.
#include "population/self_intersection.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace bodyfit::population {
namespace {

using Eigen::Vector3d;

std::vector<Vector3d> positions(const Mesh& mesh) {
  std::vector<Vector3d> p(mesh.vertexCount());
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = mesh.vertex(i);
  return p;
}

// Ray o + s·d, s ∈ [0, sMax], against triangle (a, b, c): the parameter s, or −1.
double rayTriangle(const Vector3d& o, const Vector3d& d, double sMax, const Vector3d& a,
                   const Vector3d& b, const Vector3d& c) {
  const Vector3d e1 = b - a, e2 = c - a;
  const Vector3d p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-12 * e1.squaredNorm() * d.norm()) return -1;  // parallel or degenerate
  const double inv = 1 / det;
  const Vector3d t = o - a;
  const double u = t.dot(p) * inv;
  if (u < 0 || u > 1) return -1;
  const Vector3d q = t.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0 || u + v > 1) return -1;
  const double s = e2.dot(q) * inv;
  return (s >= 0 && s <= sMax) ? s : -1;
}

bool trianglesIntersect(const std::array<Vector3d, 3>& t, const std::array<Vector3d, 3>& u) {
  for (int k = 0; k < 3; ++k) {
    const Vector3d& a = t[k];
    const Vector3d d = t[(k + 1) % 3] - a;
    if (rayTriangle(a, d, 1.0, u[0], u[1], u[2]) >= 0) return true;
  }
  for (int k = 0; k < 3; ++k) {
    const Vector3d& a = u[k];
    const Vector3d d = u[(k + 1) % 3] - a;
    if (rayTriangle(a, d, 1.0, t[0], t[1], t[2]) >= 0) return true;
  }
  return false;
}

struct Box {
  Vector3d min, max;
};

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
  // Regions left out: MakeHuman's own creases fold and touch there on the default body already
  // (toes: 40 triangle pairs; nostrils and eyes: 10; ear and eyelid triangles flip under the
  // default macros), and none of it is body shape. Head = above neck_front, feet = below
  // ankle_narrow_l, hands = arm vertices below stylion_l.
  auto landmarkY = [&](const char* name, double& y) {
    for (const Landmark& l : set.landmarks)
      if (l.name == name) {
        y = 0;
        for (std::size_t k = 0; k < l.vertices.size(); ++k)
          y += l.weights[k] * p[l.vertices[k]].y();
        return true;
      }
    return false;
  };
  double headY = 0, footY = 0, handY = 0;
  if (!landmarkY("neck_front", headY) || !landmarkY("ankle_narrow_l", footY) ||
      !landmarkY("stylion_l", handY))
    return Status(ErrorCode::kInvalidArgument,
                  "self-intersection: the measurement set lacks neck_front / ankle_narrow_l / "
                  "stylion_l");
  std::vector<bool> ignored(n, false);
  for (std::size_t v = 0; v < n; ++v)
    ignored[v] = p[v].y() > headY || p[v].y() < footY || (arm[v] && p[v].y() < handY);
  c.ignoredTriangle_.assign(templateMesh.triangleCount(), false);
  // The natal cleft: within 40 mm of the midline on the template, behind the crotch, from 30 mm
  // below it up to the back waist. The buttocks touch there; the mesh shows contact as a shallow
  // fold.
  double backWaistY = 0, crotchZ = 0;
  const Landmark* crotch = nullptr;
  for (const Landmark& l : set.landmarks)
    if (l.name == "crotch") crotch = &l;
  if (!landmarkY("back_waist", backWaistY) || crotch == nullptr)
    return Status(ErrorCode::kInvalidArgument,
                  "self-intersection: the measurement set lacks crotch / back_waist");
  for (std::size_t k = 0; k < crotch->vertices.size(); ++k)
    crotchZ += crotch->weights[k] * p[crotch->vertices[k]].z();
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
  for (std::size_t f = 0; f < templateMesh.triangleCount(); ++f)
    c.ignoredTriangle_[f] =
        ignored[idx[3 * f]] && ignored[idx[3 * f + 1]] && ignored[idx[3 * f + 2]];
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
  return countIntersectingPairs(mesh, nullptr, nullptr);
}

std::size_t SelfIntersectionChecker::countIntersectingPairs(
    const Mesh& mesh, const std::vector<bool>* ignored,
    std::vector<std::pair<uint32_t, uint32_t>>* pairs) {
  const std::size_t triangles = mesh.triangleCount();
  if (triangles == 0) return 0;
  const std::vector<Vector3d> p = positions(mesh);
  const auto& idx = mesh.indices;
  std::vector<Box> boxes(triangles);
  Box all{Vector3d::Constant(std::numeric_limits<double>::infinity()),
          Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  double edgeSum = 0;
  for (std::size_t f = 0; f < triangles; ++f) {
    const Vector3d &a = p[idx[3 * f]], &b = p[idx[3 * f + 1]], &c = p[idx[3 * f + 2]];
    boxes[f] = {a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c)};
    all.min = all.min.cwiseMin(boxes[f].min);
    all.max = all.max.cwiseMax(boxes[f].max);
    edgeSum += (b - a).norm() + (c - b).norm() + (a - c).norm();
  }
  // Cells of about two mean edge lengths: few triangles per cell, few cells per triangle.
  double cell = std::max(2 * edgeSum / (3.0 * triangles), 1e-9);
  const Vector3d extent = all.max - all.min;
  while ((std::floor(extent.x() / cell) + 1) * (std::floor(extent.y() / cell) + 1) *
             (std::floor(extent.z() / cell) + 1) >
         4e6)
    cell *= 1.5;
  const std::array<long, 3> dims = {static_cast<long>(extent.x() / cell) + 1,
                                    static_cast<long>(extent.y() / cell) + 1,
                                    static_cast<long>(extent.z() / cell) + 1};
  auto coord = [&](double v, int axis) {
    return std::clamp(static_cast<long>((v - all.min[axis]) / cell), 0L, dims[axis] - 1);
  };
  auto cellIndex = [&](long x, long y, long z) { return (z * dims[1] + y) * dims[0] + x; };
  // Counting sort of (cell, triangle) into CSR.
  const std::size_t cellCount = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]);
  std::vector<uint32_t> start(cellCount + 1, 0);
  auto forCells = [&](const Box& b, auto&& fn) {
    for (long z = coord(b.min.z(), 2); z <= coord(b.max.z(), 2); ++z)
      for (long y = coord(b.min.y(), 1); y <= coord(b.max.y(), 1); ++y)
        for (long x = coord(b.min.x(), 0); x <= coord(b.max.x(), 0); ++x) fn(cellIndex(x, y, z));
  };
  for (std::size_t f = 0; f < triangles; ++f) forCells(boxes[f], [&](long c) { ++start[c + 1]; });
  for (std::size_t c = 0; c < cellCount; ++c) start[c + 1] += start[c];
  std::vector<uint32_t> fill(start.begin(), start.end() - 1), items(start.back());
  for (std::size_t f = 0; f < triangles; ++f)
    forCells(boxes[f], [&](long c) { items[fill[c]++] = static_cast<uint32_t>(f); });

  std::size_t count = 0;
  for (long z = 0; z < dims[2]; ++z)
    for (long y = 0; y < dims[1]; ++y)
      for (long x = 0; x < dims[0]; ++x) {
        const long c = cellIndex(x, y, z);
        for (uint32_t a = start[c]; a < start[c + 1]; ++a)
          for (uint32_t b = a + 1; b < start[c + 1]; ++b) {
            const uint32_t i = items[a], j = items[b];
            if (ignored && (*ignored)[i] && (*ignored)[j]) continue;
            const Box& bi = boxes[i];
            const Box& bj = boxes[j];
            const Vector3d lo = bi.min.cwiseMax(bj.min), hi = bi.max.cwiseMin(bj.max);
            if ((lo.array() > hi.array()).any()) continue;
            // Test each pair once: in the cell holding the low corner of the boxes' overlap.
            if (coord(lo.x(), 0) != x || coord(lo.y(), 1) != y || coord(lo.z(), 2) != z) continue;
            const uint32_t* ti = &idx[3 * i];
            const uint32_t* tj = &idx[3 * j];
            bool shared = false;
            for (int u = 0; u < 3; ++u)
              for (int v = 0; v < 3; ++v) shared |= ti[u] == tj[v];
            if (shared) continue;
            if (trianglesIntersect({p[ti[0]], p[ti[1]], p[ti[2]]},
                                   {p[tj[0]], p[tj[1]], p[tj[2]]})) {
              ++count;
              if (pairs) pairs->emplace_back(std::min(i, j), std::max(i, j));
            }
          }
      }
  return count;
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
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  report.intersecting = countIntersectingPairs(body, &ignoredTriangle_, &pairs);
  auto centroidX = [&](uint32_t f) {
    return p[idx[3 * f]].x() + p[idx[3 * f + 1]].x() + p[idx[3 * f + 2]].x();
  };
  for (const auto& [a, b] : pairs) report.sameSidePairs += (centroidX(a) > 0) == (centroidX(b) > 0);
  if (where) report.pairs = std::move(pairs);
  return report;
}

}  // namespace bodyfit::population
