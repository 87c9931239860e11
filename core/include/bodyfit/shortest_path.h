// Shortest vertex paths along mesh edges (Dijkstra, edge length as cost): how geodesic
// measurements get their fixed vertex path, found once on the template (METHOD.md §3).
#pragma once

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

}  // namespace bodyfit
