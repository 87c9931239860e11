// A bodyfit Mesh as a CGAL Surface_mesh, for the CGAL references (test-only). Every triangle must
// be accepted: a rejected one (non-manifold) is a test failure, not a silent hole.
#pragma once

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <gtest/gtest.h>

#include <vector>

#include "bodyfit/mesh.h"

namespace bodyfit::reference {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using CgalMesh = CGAL::Surface_mesh<Kernel::Point_3>;

inline CgalMesh toCgal(const Mesh& mesh) {
  CgalMesh result;
  std::vector<CgalMesh::Vertex_index> vertices;
  vertices.reserve(mesh.vertexCount());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Eigen::Vector3d p = mesh.vertex(v);
    vertices.push_back(result.add_vertex(Kernel::Point_3(p.x(), p.y(), p.z())));
  }
  for (std::size_t f = 0; f < mesh.triangleCount(); ++f) {
    const auto face =
        result.add_face(vertices[mesh.indices[3 * f]], vertices[mesh.indices[3 * f + 1]],
                        vertices[mesh.indices[3 * f + 2]]);
    EXPECT_NE(face, CgalMesh::null_face()) << "CGAL rejected triangle " << f;
  }
  return result;
}

}  // namespace bodyfit::reference
