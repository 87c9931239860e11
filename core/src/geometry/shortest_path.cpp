// Dijkstra's algorithm on the vertex–edge graph, with a binary heap.
#include "bodyfit/shortest_path.h"

#include <algorithm>
#include <functional>
#include <limits>
#include <queue>

namespace bodyfit {

Result<std::vector<uint32_t>> shortestPath(const HalfedgeMesh& topology, const Mesh& mesh,
                                           uint32_t from, uint32_t to,
                                           const std::vector<bool>& allowed) {
  const uint32_t n = topology.vertexCount();
  if (from >= n || to >= n || mesh.vertexCount() != n)
    return Status(ErrorCode::kInvalidArgument, "shortestPath: vertex id out of range");
  if (!allowed.empty() && (allowed.size() != n || !allowed[from] || !allowed[to]))
    return Status(ErrorCode::kInvalidArgument, "shortestPath: an end vertex is not allowed");
  const std::vector<std::vector<uint32_t>> neighbours = topology.vertexNeighbours();
  std::vector<double> distance(n, std::numeric_limits<double>::infinity());
  std::vector<uint32_t> previous(n, HalfedgeMesh::kInvalid);
  using Entry = std::pair<double, uint32_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  distance[from] = 0;
  queue.emplace(0.0, from);
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > distance[v]) continue;
    if (v == to) break;
    for (uint32_t w : neighbours[v]) {
      if (!allowed.empty() && !allowed[w]) continue;
      const double candidate = d + (mesh.vertex(v) - mesh.vertex(w)).norm();
      if (candidate < distance[w]) {
        distance[w] = candidate;
        previous[w] = v;
        queue.emplace(candidate, w);
      }
    }
  }
  if (previous[to] == HalfedgeMesh::kInvalid && from != to)
    return Status(
        ErrorCode::kNoIntersection,
        "shortestPath: no path from vertex " + std::to_string(from) + " to " + std::to_string(to));
  std::vector<uint32_t> path = {to};
  while (path.back() != from) path.push_back(previous[path.back()]);
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace bodyfit
