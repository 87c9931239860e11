// Half-edge connectivity over a triangle Mesh (geometry-central's navigator idiom).
//
// Half-edge h of triangle f = h / 3 runs from corner (h % 3) to corner (h % 3 + 1) % 3 of f, so
// next / prev / face are arithmetic and only twins are stored. Built once per topology: every body
// shares the template's connectivity, so measurement code builds this once and reuses it.
#pragma once

#include <cstdint>
#include <vector>

#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit {

class HalfedgeMesh {
 public:
  static constexpr uint32_t kInvalid = 0xffffffffu;

  // Builds connectivity. Fails (InvalidArgument) only on malformed arrays (validateMeshData) or a
  // degenerate triangle that repeats a vertex; open, non-manifold or inconsistently oriented
  // meshes build fine and are reported by the queries below and by validate().
  static Result<HalfedgeMesh> build(const Mesh& mesh);

  uint32_t vertexCount() const { return vertexCount_; }
  uint32_t faceCount() const { return static_cast<uint32_t>(tip_.size() / 3); }
  uint32_t halfedgeCount() const { return static_cast<uint32_t>(tip_.size()); }

  // Navigation. twin() is kInvalid on a boundary half-edge or on a non-manifold edge.
  uint32_t next(uint32_t h) const { return h - h % 3 + (h % 3 + 1) % 3; }
  uint32_t prev(uint32_t h) const { return h - h % 3 + (h % 3 + 2) % 3; }
  uint32_t face(uint32_t h) const { return h / 3; }
  uint32_t twin(uint32_t h) const { return twin_[h]; }
  uint32_t tip(uint32_t h) const { return tip_[h]; }
  uint32_t tail(uint32_t h) const { return tip_[prev(h)]; }
  uint32_t faceHalfedge(uint32_t f) const { return 3 * f; }
  // One outgoing half-edge of v (kInvalid for an isolated vertex). For a boundary vertex on a
  // manifold mesh it is the boundary one, so a ccw walk covers the whole fan.
  uint32_t vertexHalfedge(uint32_t v) const { return vertexHalfedge_[v]; }

  bool isBoundary(uint32_t h) const { return twin_[h] == kInvalid && !nonManifoldHalfedge_[h]; }
  // True when the edge of h is shared by more than two faces or by two faces with the same
  // direction (an orientation flip).
  bool isNonManifoldEdge(uint32_t h) const { return nonManifoldHalfedge_[h]; }

  // Neighbouring vertices of every vertex, each sorted ascending (the 1-ring as an adjacency list).
  std::vector<std::vector<uint32_t>> vertexNeighbours() const;

  std::size_t boundaryHalfedgeCount() const;
  std::size_t nonManifoldEdgeCount() const;  // counted once per undirected edge
  std::size_t nonManifoldVertexCount()
      const;  // vertices whose fan is not a single disk / half-disk
  std::size_t connectedComponentCount() const;
  std::size_t edgeCount() const;  // undirected edges
  // V − E + F over the whole mesh.
  long eulerCharacteristic() const;

  // Ok iff the mesh is closed (no boundary), edge- and vertex-manifold and consistently oriented;
  // otherwise kTopology with the first problem found and how many there are.
  Status validate() const;

 private:
  uint32_t vertexCount_ = 0;
  std::vector<uint32_t> tip_;
  std::vector<uint32_t> twin_;
  std::vector<uint32_t> vertexHalfedge_;
  std::vector<bool> nonManifoldHalfedge_;
};

}  // namespace bodyfit
