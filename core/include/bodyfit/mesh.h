// The flat, GL-ready triangle mesh that is bodyfit's I/O type (manifold's MeshGL idiom): positions
// map 1:1 to a three.js Float32 BufferAttribute, indices to a Uint32 index attribute.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products on vertex()
#include <cstddef>
#include <cstdint>
#include <vector>

#include "bodyfit/status.h"

namespace bodyfit {

struct Mesh {
  std::vector<float> positions;   // x0 y0 z0 x1 y1 z1 ... (millimetres for bodies)
  std::vector<uint32_t> indices;  // three per triangle, counter-clockwise seen from outside

  std::size_t vertexCount() const { return positions.size() / 3; }
  std::size_t triangleCount() const { return indices.size() / 3; }
  Eigen::Vector3d vertex(std::size_t i) const {
    return {positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]};
  }
  void setVertex(std::size_t i, const Eigen::Vector3d& p) {
    positions[3 * i] = static_cast<float>(p.x());
    positions[3 * i + 1] = static_cast<float>(p.y());
    positions[3 * i + 2] = static_cast<float>(p.z());
  }
};

struct BoundingBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  Eigen::Vector3d size() const { return max - min; }
  Eigen::Vector3d center() const { return (min + max) / 2; }
};

// Checks the arrays themselves: sizes are multiples of 3, at least one triangle, every index is in
// range, every coordinate is finite. InvalidArgument names the first bad vertex / triangle.
Status validateMeshData(const Mesh& mesh);

// Axis-aligned bounds of all vertices. Precondition: at least one vertex.
BoundingBox boundingBox(const Mesh& mesh);

// Signed volume enclosed by the triangles, Σ p_a·(p_b × p_c) / 6 (positive for a closed mesh
// oriented outwards). Units: the cube of the position unit. Only meaningful for a closed mesh:
// callers that need a real volume check closedness (HalfedgeMesh::validate) first.
double signedVolume(const Mesh& mesh);

}  // namespace bodyfit
