// One girth, written once: where its plane goes, which part of the cut the tape goes around, the
// frozen-cut perimeter with its gradient and the moving-cut gradient. The measurer (measure.cpp,
// and through it the refiner) and the body Jacobian (core/offline, body_jacobian.cpp) take girths
// through here. Private to the core.
//
// Frozen cut: the cut points keep their edges (a, b), their parameters t and the hull order
// while the vertices move, q = (1 − t) p_a + t p_b, so the points ride on the surface; this is the
// gradient the measurer reports. Moving cut: t(p_a, p_b, plane) and the plane (origin landmark
// + offset along the normal; normal from the axis or "through" landmarks) move with the
// vertices, hull membership and loop choice held fixed; this is the derivative of the re-cut
// girth wherever the hull does not change.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "bodyfit/halfedge.h"
#include "bodyfit/measure.h"
#include "bodyfit/mesh.h"
#include "bodyfit/status.h"
#include "geometry/plane_cut.h"

namespace bodyfit::girth {

// Accumulates ∂m/∂p_v; finish() sorts by vertex and merges duplicates. Disabled, add() does
// nothing (a measurement taken without gradients).
class GradientBuilder {
 public:
  explicit GradientBuilder(bool enabled = true) : enabled_(enabled) {}
  void add(uint32_t v, const Eigen::Vector3d& d) {
    if (enabled_) entries_.emplace_back(v, d);
  }
  // Σ_k weights[k] · d on the landmark's vertices.
  void addLandmark(const Landmark& l, const Eigen::Vector3d& d);
  SparseGradient finish();

 private:
  bool enabled_;
  std::vector<std::pair<uint32_t, Eigen::Vector3d>> entries_;
};

// A girth's landmarks as indices into MeasurementSet::landmarks (−1: not named or not found).
struct Landmarks {
  int origin = -1, axisFrom = -1, axisTo = -1, through = -1, reference = -1;
};
// The definition's landmark names looked up in `set`.
Landmarks resolve(const MeasurementSet& set, const MeasurementDefinition& m);
// True when every landmark the definition's plane and loop choice need was found.
bool complete(const MeasurementDefinition& m, const Landmarks& l);

// The girth's plane on `body`, from its landmarks (GirthPlane says how). Its normal is not
// finite when the landmarks that define it coincide. Precondition: complete(m, l).
geometry::Plane placePlane(const MeasurementSet& set, const MeasurementDefinition& m,
                           const Landmarks& l, const Mesh& body);

// The plane and the hull points the tape goes around, in hull order.
struct Cut {
  geometry::Plane plane;
  std::vector<geometry::CutPoint> hull;
};
// Cuts `body` with the girth's plane, picks the loop (the one nearest the reference landmark, or
// every loop for allLoops), keeps the points the definition's Keep asks for (arm: per vertex,
// MeasurementSet::armVertices) and takes their convex hull. NoIntersection naming the girth when
// the plane is undefined, misses the body or leaves a degenerate cut. `topology` is the
// template's.
Result<Cut> cut(const HalfedgeMesh& topology, const std::vector<bool>& arm,
                const MeasurementSet& set, const MeasurementDefinition& m, const Landmarks& l,
                const Mesh& body);

// The perimeter of `hull` with its points moved with `body`'s vertices at fixed t (the frozen
// cut), and its exact gradient into `g` when given.
double frozenPerimeter(const std::vector<geometry::CutPoint>& hull, const Mesh& body,
                       GradientBuilder* g);

// The hull a measurement reported (MeasurementExplain: plane and hull points) back as cut points
// (edges and t), by cutting `body` with the same plane. InvalidArgument when a hull point is not
// a point of that cut.
Result<std::vector<geometry::CutPoint>> hullOf(const HalfedgeMesh& topology, const Mesh& body,
                                               const MeasurementExplain& explain);

// The moving-cut gradient ∂girth/∂p_v on `body`, for the hull cut by `plane` (placePlane's on
// this body). An edge lying in the plane (t undefined) keeps its frozen part only.
// Precondition: complete(m, l), hull.size() ≥ 3.
SparseGradient movingCutGradient(const MeasurementSet& set, const MeasurementDefinition& m,
                                 const Landmarks& l, const Mesh& body, const geometry::Plane& plane,
                                 const std::vector<geometry::CutPoint>& hull);

}  // namespace bodyfit::girth
