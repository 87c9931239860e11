#include "fit/untangle.h"

#include <algorithm>
#include <utility>

#include "bodyfit/self_intersection.h"

namespace bodyfit::fit {

using Eigen::Vector3d;

Untangler::Untangler(const Mesh& templateMesh, std::vector<bool> exemptTriangles) {
  for (uint32_t f = 0; f < exemptTriangles.size(); ++f)
    if (!exemptTriangles[f]) checked_.push_back(f);
  // Vertex adjacency as CSR: one allocation, not one vector per vertex (a first load in wasm
  // pays for every allocation).
  const auto& idx = templateMesh.indices;
  const std::size_t n = templateMesh.vertexCount();
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  edges.reserve(idx.size() * 2);
  for (std::size_t f = 0; f < templateMesh.triangleCount(); ++f)
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = idx[3 * f + k], b = idx[3 * f + (k + 1) % 3];
      edges.emplace_back(a, b);
      edges.emplace_back(b, a);
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  neighbourStart_.assign(n + 1, 0);
  for (const auto& e : edges) ++neighbourStart_[e.first + 1];
  for (std::size_t v = 0; v < n; ++v) neighbourStart_[v + 1] += neighbourStart_[v];
  neighbours_.reserve(edges.size());
  for (const auto& e : edges) neighbours_.push_back(e.second);
}

std::size_t Untangler::countPairs(const Mesh& body) const {
  return intersectingTrianglePairsAmong(body, checked_).size();
}

UntangleReport Untangler::untangle(Mesh& body, const UntangleOptions& options) const {
  UntangleReport report;
  const std::size_t n = body.vertexCount();
  std::vector<std::pair<uint32_t, uint32_t>> pairs = intersectingTrianglePairsAmong(body, checked_);
  report.pairsBefore = pairs.size();
  const Mesh original = pairs.empty() ? Mesh{} : body;
  std::vector<Vector3d> faded;
  double step = 1;
  bool bodyMoved = true;  // the push below depends only on the body and its crossing pairs
  // Steps that keep the count are taken too (a fold can need a push through a plateau), so the
  // body with the fewest pairs seen is what is returned.
  Mesh bestBody = original;
  std::size_t fewest = pairs.size();
  while (!pairs.empty() && report.iterations < options.maxIterations) {
    ++report.iterations;
    if (bodyMoved) faded = pushApart(body, pairs, options);
    // A step is kept unless it leaves more crossing pairs; otherwise it is halved. Tight folds
    // can answer a full push with new crossings next to the old ones.
    Mesh trial = body;
    for (std::size_t v = 0; v < n; ++v)
      for (int c = 0; c < 3; ++c)
        trial.positions[3 * v + c] += static_cast<float>(step * faded[v][c]);
    std::vector<std::pair<uint32_t, uint32_t>> trialPairs =
        intersectingTrianglePairsAmong(trial, checked_);
    bodyMoved = trialPairs.size() <= pairs.size();
    if (bodyMoved) {
      body = std::move(trial);
      pairs = std::move(trialPairs);
      if (pairs.size() < fewest) {
        bestBody = body;
        fewest = pairs.size();
      }
      step = std::min(1.0, 2 * step);
    } else if ((step *= 0.5) < 0.1) {
      break;
    }
  }
  report.pairsAfter = fewest;
  if (report.pairsBefore > 0) {
    body = std::move(bestBody);
    for (std::size_t v = 0; v < n; ++v)
      report.maxMoveMm = std::max(report.maxMoveMm, (body.vertex(v) - original.vertex(v)).norm());
  }
  return report;
}

std::vector<Vector3d> Untangler::pushApart(const Mesh& body,
                                           const std::vector<std::pair<uint32_t, uint32_t>>& pairs,
                                           const UntangleOptions& options) const {
  const std::size_t n = body.vertexCount();
  const auto& idx = body.indices;
  std::vector<Vector3d> push(n, Vector3d::Zero());
  std::vector<bool> seed(n, false);
  // Vertices of triangle `a` behind the plane of triangle `b`, out along b's normal.
  auto pushOut = [&](uint32_t a, uint32_t b) {
    const Vector3d b0 = body.vertex(idx[3 * b]);
    Vector3d normal = (body.vertex(idx[3 * b + 1]) - b0).cross(body.vertex(idx[3 * b + 2]) - b0);
    if (normal.norm() == 0) return;
    normal.normalize();
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = idx[3 * a + k];
      const double depth = options.clearanceMm - (body.vertex(v) - b0).dot(normal);
      if (depth <= 0) continue;
      const Vector3d move = 0.5 * depth * normal;
      if (move.squaredNorm() > push[v].squaredNorm()) push[v] = move;
      seed[v] = true;
    }
  };
  for (const auto& [a, b] : pairs) {
    pushOut(a, b);
    pushOut(b, a);
  }
  // Fade: each ring takes the mean of its pushed neighbours' moves, halved; seeds keep theirs.
  std::vector<Vector3d> faded = push;
  for (int ring = 0; ring < options.smoothingRings; ++ring) {
    std::vector<Vector3d> next = faded;
    for (std::size_t v = 0; v < n; ++v) {
      if (seed[v]) continue;
      Vector3d sum = Vector3d::Zero();
      int count = 0;
      for (uint32_t k = neighbourStart_[v]; k < neighbourStart_[v + 1]; ++k) {
        const uint32_t u = neighbours_[k];
        if (faded[u].squaredNorm() > 0) sum += faded[u], ++count;
      }
      if (count > 0) next[v] = 0.5 * sum / count;
    }
    faded = std::move(next);
  }
  return faded;
}

}  // namespace bodyfit::fit
