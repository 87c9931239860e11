// Shortest paths on a mesh, found once on the template for the geodesic measurements
// (docs/method.md §3): along the edges (Dijkstra, edge length as cost) and across the faces (the
// tape's path).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "bodyfit/halfedge.h"
#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit {

// The vertices of a shortest edge path from `from` to `to`, both included. When `allowed` is not
// empty, the path may only use vertices with allowed[v] (e.g. the body's midline). InvalidArgument
// for ids out of range; NoIntersection when no such path exists.
Result<std::vector<uint32_t>> shortestPath(const HalfedgeMesh& topology, const Mesh& mesh,
                                           uint32_t from, uint32_t to,
                                           const std::vector<bool>& allowed = {});

// A point of a surface path: (1 − t)·p[a] + t·p[b] on the mesh edge a–b. A vertex is {v, v, 0}.
struct PathPoint {
  uint32_t a = 0, b = 0;
  double t = 0;
  bool isVertex() const { return a == b; }
  Eigen::Vector3d on(const Mesh& mesh) const {
    return (1 - t) * mesh.vertex(a) + t * mesh.vertex(b);
  }
};

// The shortest path across the faces from vertex `from` to vertex `to`: a polyline whose
// consecutive points share a triangle, so every segment lies on the surface. Unlike an edge path
// (which zigzags along the mesh lines, 4–5 % long on a body's arm), it is the tape's path.
// Found by Dijkstra over `steinerPerEdge` evenly spaced points on every edge (vertices only as
// ends), then every edge point slides along its edge until no slide shortens the path: the length
// is then stationary for that sequence of edges, a geodesic.
// InvalidArgument for ids out of range or steinerPerEdge < 1; NoIntersection when `to` cannot be
// reached.
Result<std::vector<PathPoint>> shortestSurfacePath(const Mesh& mesh, uint32_t from, uint32_t to,
                                                   int steinerPerEdge = 6);

// Σ |p_k − p_k+1| on `mesh`.
double pathLength(const std::vector<PathPoint>& path, const Mesh& mesh);

}  // namespace bodyfit
