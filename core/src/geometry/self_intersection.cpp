// The self-intersection test: see bodyfit/self_intersection.h.
#include "bodyfit/self_intersection.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace bodyfit {
namespace {

using Eigen::Vector3d;

struct Box {
  Vector3d min, max;
};

// True when every vertex of `t` lies strictly on one side of the plane of `u`: then no edge of
// either can cross the other (an edge of u lies in that plane, which t does not reach).
bool strictlyOnOneSide(const std::array<Vector3d, 3>& t, const std::array<Vector3d, 3>& u) {
  const Vector3d n = (u[1] - u[0]).cross(u[2] - u[0]);
  const double d0 = n.dot(t[0] - u[0]), d1 = n.dot(t[1] - u[0]), d2 = n.dot(t[2] - u[0]);
  return (d0 > 0 && d1 > 0 && d2 > 0) || (d0 < 0 && d1 < 0 && d2 < 0);
}

bool trianglesIntersect(const std::array<Vector3d, 3>& t, const std::array<Vector3d, 3>& u) {
  // Most candidate pairs are near neighbours on the surface: the plane test rejects them cheaply.
  if (strictlyOnOneSide(t, u) || strictlyOnOneSide(u, t)) return false;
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

}  // namespace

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

namespace {

// The pairs among the triangles `tris` (ids into mesh), skipping pairs of two `ignored` ones.
std::vector<std::pair<uint32_t, uint32_t>> pairsAmong(const Mesh& mesh,
                                                      const std::vector<uint32_t>& tris,
                                                      const std::vector<bool>* ignored) {
  std::vector<std::pair<uint32_t, uint32_t>> out;
  if (tris.empty()) return out;
  std::vector<Vector3d> p(mesh.vertexCount());
  for (std::size_t i = 0; i < p.size(); ++i) p[i] = mesh.vertex(i);

  const auto& idx = mesh.indices;
  std::vector<Box> boxes(tris.size());  // by position in `tris`
  Box all{Vector3d::Constant(std::numeric_limits<double>::infinity()),
          Vector3d::Constant(-std::numeric_limits<double>::infinity())};
  double edgeSum = 0;
  for (std::size_t k = 0; k < tris.size(); ++k) {
    const uint32_t f = tris[k];
    const Vector3d &a = p[idx[3 * f]], &b = p[idx[3 * f + 1]], &c = p[idx[3 * f + 2]];
    boxes[k] = {a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c)};
    all.min = all.min.cwiseMin(boxes[k].min);
    all.max = all.max.cwiseMax(boxes[k].max);
    edgeSum += (b - a).norm() + (c - b).norm() + (a - c).norm();
  }
  // Cells of about two mean edge lengths: few triangles per cell, few cells per triangle.
  double cell = std::max(2 * edgeSum / (3.0 * static_cast<double>(tris.size())), 1e-9);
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
  for (std::size_t k = 0; k < tris.size(); ++k) forCells(boxes[k], [&](long c) { ++start[c + 1]; });
  for (std::size_t c = 0; c < cellCount; ++c) start[c + 1] += start[c];
  std::vector<uint32_t> fill(start.begin(), start.end() - 1), items(start.back());
  for (std::size_t k = 0; k < tris.size(); ++k)
    forCells(boxes[k], [&](long c) { items[fill[c]++] = static_cast<uint32_t>(k); });

  for (long z = 0; z < dims[2]; ++z)
    for (long y = 0; y < dims[1]; ++y)
      for (long x = 0; x < dims[0]; ++x) {
        const long c = cellIndex(x, y, z);
        for (uint32_t a = start[c]; a < start[c + 1]; ++a)
          for (uint32_t b = a + 1; b < start[c + 1]; ++b) {
            const Box& bi = boxes[items[a]];
            const Box& bj = boxes[items[b]];
            const uint32_t i = tris[items[a]], j = tris[items[b]];
            if (ignored && (*ignored)[i] && (*ignored)[j]) continue;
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
              out.emplace_back(std::min(i, j), std::max(i, j));
            }
          }
      }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

std::vector<std::pair<uint32_t, uint32_t>> intersectingTrianglePairs(
    const Mesh& mesh, const std::vector<bool>* ignoredTriangles) {
  std::vector<uint32_t> all(mesh.triangleCount());
  for (uint32_t f = 0; f < all.size(); ++f) all[f] = f;
  return pairsAmong(mesh, all, ignoredTriangles);
}

std::vector<std::pair<uint32_t, uint32_t>> intersectingTrianglePairsAmong(
    const Mesh& mesh, const std::vector<uint32_t>& triangles) {
  return pairsAmong(mesh, triangles, nullptr);
}

std::vector<bool> trianglesWithAllVertices(const Mesh& mesh, const std::vector<bool>& vertices) {
  std::vector<bool> out(mesh.triangleCount(), false);
  for (std::size_t f = 0; f < out.size(); ++f)
    out[f] = vertices[mesh.indices[3 * f]] && vertices[mesh.indices[3 * f + 1]] &&
             vertices[mesh.indices[3 * f + 2]];
  return out;
}

}  // namespace bodyfit
