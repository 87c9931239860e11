// Half-edge connectivity for an indexed triangle mesh.
//
// Twins are found without a hash table: half-edges are bucketed by their lower endpoint with a
// counting sort (O(V + H)), then each bucket, a handful of entries on a body mesh, is sorted by the
// upper endpoint. Equal runs are the uses of one undirected edge; a run of two opposite half-edges
// is a twin pair and every other run of two or more is non-manifold. The per-vertex bucketing is
// the one meshoptimizer's simplifier uses for its edge adjacency; manifold sorts edge keys instead.
#include "bodyfit/halfedge.h"

#include <algorithm>
#include <cstdio>
#include <string>
#include <utility>

#include "util/text.h"

namespace bodyfit {
namespace {

// One half-edge seen as a use of an undirected edge {lo, hi}.
struct EdgeUse {
  uint32_t lo;
  uint32_t hi;
  uint32_t halfedge;
};

bool operator<(const EdgeUse& a, const EdgeUse& b) {
  if (a.lo != b.lo) return a.lo < b.lo;
  if (a.hi != b.hi) return a.hi < b.hi;
  return a.halfedge < b.halfedge;
}

EdgeUse edgeUse(const HalfedgeMesh& mesh, uint32_t h) {
  const uint32_t a = mesh.tail(h);
  const uint32_t b = mesh.tip(h);
  return {std::min(a, b), std::max(a, b), h};
}

// The non-manifold half-edges grouped by undirected edge: [first, last) runs of equal {lo, hi}.
// Non-manifold edges are rare, so collecting them on demand costs one pass over the flags.
std::vector<EdgeUse> sortedNonManifoldUses(const HalfedgeMesh& mesh) {
  std::vector<EdgeUse> uses;
  for (uint32_t h = 0; h < mesh.halfedgeCount(); ++h) {
    if (mesh.isNonManifoldEdge(h)) uses.push_back(edgeUse(mesh, h));
  }
  std::sort(uses.begin(), uses.end());
  return uses;
}

std::size_t runEnd(const std::vector<EdgeUse>& uses, std::size_t first) {
  std::size_t last = first + 1;
  while (last < uses.size() && uses[last].lo == uses[first].lo && uses[last].hi == uses[first].hi) {
    ++last;
  }
  return last;
}

// Vertices whose incident faces are not one fan connected through manifold edges. The walk
// cannot cross a non-manifold edge, so the endpoints of such edges are reported as well.
std::vector<uint32_t> nonManifoldVertices(const HalfedgeMesh& mesh) {
  constexpr uint32_t kInvalid = HalfedgeMesh::kInvalid;
  std::vector<uint32_t> faceCount(mesh.vertexCount(), 0);
  for (uint32_t h = 0; h < mesh.halfedgeCount(); ++h) ++faceCount[mesh.tail(h)];

  std::vector<uint32_t> result;
  for (uint32_t v = 0; v < mesh.vertexCount(); ++v) {
    if (faceCount[v] == 0) continue;
    const uint32_t start = mesh.vertexHalfedge(v);
    uint32_t fan = 1;
    bool closed = false;
    // h -> twin(prev(h)) is injective, so this orbit either returns to start or stops at a
    // missing twin: it cannot loop forever.
    for (uint32_t h = start;;) {
      const uint32_t t = mesh.twin(mesh.prev(h));
      if (t == kInvalid) break;
      if (t == start) {
        closed = true;
        break;
      }
      ++fan;
      h = t;
    }
    // vertexHalfedge starts an open fan at its boundary edge, but on a non-manifold vertex the
    // start may sit mid-fan: walk the other way too so a fan is counted whole either way.
    if (!closed) {
      for (uint32_t h = start;;) {
        const uint32_t t = mesh.twin(h);
        if (t == kInvalid) break;
        ++fan;
        h = mesh.next(t);
      }
    }
    if (fan != faceCount[v]) result.push_back(v);
  }
  return result;
}

uint32_t findRoot(std::vector<uint32_t>& parent, uint32_t x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];  // path halving
    x = parent[x];
  }
  return x;
}

void unite(std::vector<uint32_t>& parent, uint32_t a, uint32_t b) {
  a = findRoot(parent, a);
  b = findRoot(parent, b);
  // Attaching the larger root under the smaller keeps trees shallow enough with path halving and
  // needs no rank array.
  if (a < b) std::swap(a, b);
  parent[a] = b;
}

}  // namespace

Result<HalfedgeMesh> HalfedgeMesh::build(const Mesh& mesh) {
  BODYFIT_RETURN_IF_ERROR(validateMeshData(mesh));
  if (mesh.vertexCount() >= kInvalid || mesh.indices.size() >= kInvalid) {
    return Status(ErrorCode::kInvalidArgument,
                  formatText("mesh is too large for 32-bit half-edge handles (%zu vertices, %zu "
                             "triangles)",
                             mesh.vertexCount(), mesh.triangleCount()));
  }
  HalfedgeMesh result;
  result.vertexCount_ = static_cast<uint32_t>(mesh.vertexCount());
  const uint32_t vertexCount = result.vertexCount_;
  const uint32_t halfedgeCount = static_cast<uint32_t>(mesh.indices.size());

  result.tip_.resize(halfedgeCount);
  for (uint32_t f = 0; 3 * f < halfedgeCount; ++f) {
    const uint32_t a = mesh.indices[3 * f];
    const uint32_t b = mesh.indices[3 * f + 1];
    const uint32_t c = mesh.indices[3 * f + 2];
    if (a == b || b == c || c == a) {
      return Status(
          ErrorCode::kInvalidArgument,
          formatText("triangle %u is degenerate: it repeats vertex %u", f, a == b ? a : c));
    }
    result.tip_[3 * f] = b;
    result.tip_[3 * f + 1] = c;
    result.tip_[3 * f + 2] = a;
  }

  // Half-edge h starts at corner h of the index array, so the indices are the tails.
  const uint32_t* const tails = mesh.indices.data();
  const uint32_t* const tips = result.tip_.data();

  // Counting sort of the half-edges by lower endpoint; a bucket entry keeps the upper one.
  std::vector<uint32_t> bucketStart(static_cast<std::size_t>(vertexCount) + 1, 0);
  for (uint32_t h = 0; h < halfedgeCount; ++h) ++bucketStart[std::min(tails[h], tips[h]) + 1];
  for (uint32_t v = 0; v < vertexCount; ++v) bucketStart[v + 1] += bucketStart[v];
  struct Entry {
    uint32_t hi;
    uint32_t halfedge;
    bool operator<(const Entry& o) const { return hi != o.hi ? hi < o.hi : halfedge < o.halfedge; }
  };
  std::vector<Entry> entries(halfedgeCount);
  {
    std::vector<uint32_t> cursor(bucketStart.begin(), bucketStart.end() - 1);
    for (uint32_t h = 0; h < halfedgeCount; ++h) {
      const uint32_t a = tails[h], b = tips[h];
      entries[cursor[std::min(a, b)]++] = {std::max(a, b), h};
    }
  }

  result.twin_.assign(halfedgeCount, kInvalid);
  result.nonManifoldHalfedge_.assign(halfedgeCount, false);
  for (uint32_t v = 0; v < vertexCount; ++v) {
    Entry* const first = entries.data() + bucketStart[v];
    Entry* const last = entries.data() + bucketStart[v + 1];
    // Buckets hold about twice the valence: insertion sort beats std::sort's setup there, but a
    // pathological hub vertex must not go quadratic.
    if (last - first > 32) {
      std::sort(first, last);
    } else {
      for (Entry* i = first + 1; i < last; ++i) {
        const Entry value = *i;
        Entry* j = i;
        for (; j > first && value < *(j - 1); --j) *j = *(j - 1);
        *j = value;
      }
    }
    for (Entry* runFirst = first; runFirst < last;) {
      Entry* runLast = runFirst + 1;
      while (runLast < last && runLast->hi == runFirst->hi) ++runLast;
      const uint32_t h0 = runFirst->halfedge;
      if (runLast - runFirst == 2 && tails[h0] != tails[(runFirst + 1)->halfedge]) {
        const uint32_t h1 = (runFirst + 1)->halfedge;
        result.twin_[h0] = h1;
        result.twin_[h1] = h0;
      } else if (runLast - runFirst >= 2) {
        for (Entry* e = runFirst; e < runLast; ++e) result.nonManifoldHalfedge_[e->halfedge] = true;
      }
      runFirst = runLast;
    }
  }

  result.vertexHalfedge_.assign(vertexCount, kInvalid);
  for (uint32_t h = 0; h < halfedgeCount; ++h) {
    uint32_t& chosen = result.vertexHalfedge_[tails[h]];
    if (chosen == kInvalid || (result.isBoundary(h) && !result.isBoundary(chosen))) chosen = h;
  }
  return Result<HalfedgeMesh>(std::move(result));
}

std::vector<std::vector<uint32_t>> HalfedgeMesh::vertexNeighbours() const {
  // Both directions of every half-edge, so that boundary edges appear at both ends.
  std::vector<uint32_t> degree(vertexCount_, 0);
  for (uint32_t h = 0; h < halfedgeCount(); ++h) {
    ++degree[tail(h)];
    ++degree[tip(h)];
  }
  std::vector<std::vector<uint32_t>> neighbours(vertexCount_);
  for (uint32_t v = 0; v < vertexCount_; ++v) neighbours[v].reserve(degree[v]);
  for (uint32_t h = 0; h < halfedgeCount(); ++h) {
    neighbours[tail(h)].push_back(tip(h));
    neighbours[tip(h)].push_back(tail(h));
  }
  for (std::vector<uint32_t>& ring : neighbours) {
    std::sort(ring.begin(), ring.end());
    ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
  }
  return neighbours;
}

std::size_t HalfedgeMesh::boundaryHalfedgeCount() const {
  std::size_t count = 0;
  for (uint32_t h = 0; h < halfedgeCount(); ++h) count += isBoundary(h) ? 1 : 0;
  return count;
}

std::size_t HalfedgeMesh::nonManifoldEdgeCount() const {
  const std::vector<EdgeUse> uses = sortedNonManifoldUses(*this);
  std::size_t count = 0;
  for (std::size_t first = 0; first < uses.size(); first = runEnd(uses, first)) ++count;
  return count;
}

std::size_t HalfedgeMesh::nonManifoldVertexCount() const {
  return nonManifoldVertices(*this).size();
}

std::size_t HalfedgeMesh::connectedComponentCount() const {
  std::vector<uint32_t> parent(vertexCount_);
  std::vector<bool> used(vertexCount_, false);
  for (uint32_t v = 0; v < vertexCount_; ++v) parent[v] = v;
  for (uint32_t f = 0; f < faceCount(); ++f) {
    const uint32_t a = tip_[3 * f];
    const uint32_t b = tip_[3 * f + 1];
    const uint32_t c = tip_[3 * f + 2];
    used[a] = used[b] = used[c] = true;
    unite(parent, a, b);
    unite(parent, a, c);
  }
  std::size_t count = 0;
  for (uint32_t v = 0; v < vertexCount_; ++v) count += (used[v] && parent[v] == v) ? 1 : 0;
  return count;
}

std::size_t HalfedgeMesh::edgeCount() const {
  std::size_t paired = 0;
  std::size_t boundary = 0;
  for (uint32_t h = 0; h < halfedgeCount(); ++h) {
    if (twin_[h] != kInvalid) {
      ++paired;
    } else if (!nonManifoldHalfedge_[h]) {
      ++boundary;
    }
  }
  return paired / 2 + boundary + nonManifoldEdgeCount();
}

long HalfedgeMesh::eulerCharacteristic() const {
  return static_cast<long>(vertexCount_) - static_cast<long>(edgeCount()) +
         static_cast<long>(faceCount());
}

Status HalfedgeMesh::validate() const {
  // Most severe first: next to a non-manifold edge the boundary and fan counts mean little.
  const std::vector<EdgeUse> uses = sortedNonManifoldUses(*this);
  std::size_t crowdedEdges = 0;
  std::size_t flippedEdges = 0;
  std::size_t firstCrowded = uses.size();
  std::size_t firstCrowdedLast = 0;
  std::size_t firstFlipped = uses.size();
  for (std::size_t first = 0, last = 0; first < uses.size(); first = last) {
    last = runEnd(uses, first);
    // A run of exactly two left unpaired by build() is two half-edges in the same direction.
    if (last - first > 2) {
      if (crowdedEdges++ == 0) {
        firstCrowded = first;
        firstCrowdedLast = last;
      }
    } else if (flippedEdges++ == 0) {
      firstFlipped = first;
    }
  }
  if (crowdedEdges > 0) {
    const EdgeUse& use = uses[firstCrowded];
    return Status(
        ErrorCode::kTopology,
        formatText("mesh is not edge-manifold: %zu edge(s) shared by more than two faces, "
                   "first between vertex %u and vertex %u (%zu faces)",
                   crowdedEdges, use.lo, use.hi, firstCrowdedLast - firstCrowded));
  }
  if (flippedEdges > 0) {
    const uint32_t h0 = uses[firstFlipped].halfedge;
    const uint32_t h1 = uses[firstFlipped + 1].halfedge;
    return Status(
        ErrorCode::kTopology,
        formatText("mesh is not consistently oriented: %zu edge(s) used twice in the same "
                   "direction, first from vertex %u to vertex %u (faces %u and %u)",
                   flippedEdges, tail(h0), tip(h0), face(h0), face(h1)));
  }

  const std::size_t boundary = boundaryHalfedgeCount();
  if (boundary > 0) {
    uint32_t h = 0;
    while (!isBoundary(h)) ++h;
    return Status(
        ErrorCode::kTopology,
        formatText("mesh is open: %zu boundary half-edges, first from vertex %u to vertex %u",
                   boundary, tail(h), tip(h)));
  }

  const std::vector<uint32_t> pinched = nonManifoldVertices(*this);
  if (!pinched.empty()) {
    return Status(
        ErrorCode::kTopology,
        formatText("mesh is not vertex-manifold: %zu vertex(es) whose faces do not form one "
                   "fan, first vertex %u",
                   pinched.size(), pinched.front()));
  }
  return Status::ok();
}

}  // namespace bodyfit
