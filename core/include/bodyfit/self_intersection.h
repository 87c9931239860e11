// Self-intersections of a triangle mesh: the pairs of triangles that share no vertex and
// intersect, found with a uniform grid (cells of about two edge lengths) and edge–triangle tests
// (Möller & Trumbore, "Fast, minimum storage ray-triangle intersection", JGT 2(1), 1997: two
// non-coplanar triangles intersect iff an edge of one crosses the other). The estimator untangles
// its bodies with it; the population builder's gate (tools/population) counts with it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "bodyfit/mesh.h"

namespace bodyfit {

// Ray o + s·d, s ∈ [0, sMax], against triangle (a, b, c): the parameter s of the hit, or −1.
double rayTriangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double sMax,
                   const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

// Every pair (i < j) of triangles that share no vertex and intersect. With `ignoredTriangles`
// (one flag per triangle), pairs of two ignored triangles are skipped.
std::vector<std::pair<uint32_t, uint32_t>> intersectingTrianglePairs(
    const Mesh& mesh, const std::vector<bool>* ignoredTriangles = nullptr);

// The same among `triangles` only (ids; the rest of the mesh is not looked at): several times
// faster when they are a small part of it (the body without its dense head, hands and feet).
std::vector<std::pair<uint32_t, uint32_t>> intersectingTrianglePairsAmong(
    const Mesh& mesh, const std::vector<uint32_t>& triangles);

// One flag per triangle: all three of its vertices are flagged.
std::vector<bool> trianglesWithAllVertices(const Mesh& mesh, const std::vector<bool>& vertices);

}  // namespace bodyfit
