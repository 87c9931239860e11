// Cutting a triangle mesh with a plane, and the 2D convex hull of the cut: the geometry behind
// every girth (docs/method.md §3, "Girth"). Private to the core; tests include it directly.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "bodyfit/halfedge.h"
#include "bodyfit/mesh.h"

namespace bodyfit::geometry {

struct Plane {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();  // unit length
  double signedDistance(const Eigen::Vector3d& p) const { return normal.dot(p - origin); }
};

// A point where the plane crosses mesh edge (a, b): position = (1 − t)·p_a + t·p_b, t ∈ [0, 1].
// t is held fixed when girth gradients flow back to p_a and p_b (docs/method.md §3).
struct CutPoint {
  uint32_t a = 0, b = 0;
  double t = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

// One connected curve of the cut, in walk order. `closed` is false only where the walk reached a
// mesh boundary (open meshes); on a closed manifold mesh every loop is closed.
struct CutLoop {
  std::vector<CutPoint> points;
  bool closed = true;
};

// Every loop where `plane` crosses the mesh (torso and both arms at chest height, both legs at
// thigh height ...), found by a half-edge walk: from an unvisited crossing edge, enter the face,
// leave by its other crossing edge, jump to the twin, repeat until back at the start.
// Side convention: a vertex with signedDistance >= 0 counts as above, so a vertex exactly on the
// plane never breaks a loop and no edge is crossed twice; tangent planes give no loop or a
// degenerate one, never a crash. `topology` must be built from a mesh with mesh's indices.
// Each CutPoint has a above and b below; consecutive points with equal positions (the crossings
// around a vertex on the plane) are kept once. On a mesh oriented outwards, closed loops run
// counter-clockwise seen from the side `normal` points to (holes clockwise).
std::vector<CutLoop> cutLoops(const HalfedgeMesh& topology, const Mesh& mesh, const Plane& plane);

// Two unit vectors spanning the plane orthogonal to unit `normal`, (u, v, normal) right-handed.
void planeBasis(const Eigen::Vector3d& normal, Eigen::Vector3d& u, Eigen::Vector3d& v);

// Sign of the orientation of (a, b, c): +1 counter-clockwise, −1 clockwise, 0 exactly collinear.
// Exact for any finite doubles (adaptive expansion arithmetic after a floating-point filter).
int orient2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c);

// Indices of the convex hull of `points`, counter-clockwise, starting at the lowest-then-leftmost
// point; duplicate and collinear points are dropped (Andrew's monotone chain on orient2d). Fewer
// than 3 distinct non-collinear points give the 1 or 2 extreme points.
std::vector<uint32_t> convexHull(const std::vector<Eigen::Vector2d>& points);

// Perimeter of the closed polygon through `points` in the given order (0 for fewer than 2).
double closedPolylineLength(const std::vector<Eigen::Vector3d>& points);

}  // namespace bodyfit::geometry
