// Girth geometry for stage 2: the engine's hull as cut edges (the paper's segment energy needs
// them), and the derivative of a re-cut girth, which the engine's gradient is not.
//
// The engine's girth gradient holds the cut fixed: the edges, their parameters t and the hull
// order (METHOD.md §3), so its q points leave the plane when vertices move across it, and the
// plane itself does not follow the landmarks that place it (origin; limb axis; the second point
// of the head and neck planes). The girth the engine reports after a re-cut does both. With the
// hull membership still frozen, each hull point slides along its edge e = p_b − p_a to stay on
// the moving plane n·(q − o') = 0:
//   δq = δq_frozen + e (n·δo' − δn·(q − o') − n·δq_frozen) / (n·e)
// and with g_i = ∂P/∂q_i of the perimeter P = Σ |q_i − q_{i+1}| and c_i = g_i·e_i / (n·e_i):
//   δP = Σ (g_i − c_i n)·δq_frozen,i + C n·δo − R·δn,   C = Σ c_i,  R = Σ c_i (q_i − o')
// (δn ⊥ n, so the plane offset drops out); δn follows from the landmarks defining the normal.
// Central differences agree within 3 % (refine_test.cpp). Used in Gauss–Newton it converged worse
// than the engine's gradient (docs/stage2.md): c_i is large on edges nearly parallel to the plane
// and C rewards moving the landmark to where the body is wider, so the least-energy step games
// the cut instead of reshaping the body. RefineOptions::linearisePlanes keeps it for comparison.
// The arithmetic is the girth module's (measure/girth.h): the plane placement, and the moving-cut
// gradient less its frozen part.
#include "fit/refine_internal.h"
#include "measure/girth.h"

namespace bodyfit::refine_detail {

bool girthPlaneOf(const MeasurementSet& set, const MeasurementDefinition& m, const Mesh& body,
                  geometry::Plane& plane) {
  const girth::Landmarks l = girth::resolve(set, m);
  if (!girth::complete(m, l)) return false;
  plane = girth::placePlane(set, m, l, body);
  return plane.normal.allFinite();
}

std::vector<geometry::CutPoint> hullCutPoints(const HalfedgeMesh& topology, const Mesh& body,
                                              const MeasurementExplain& explain) {
  Result<std::vector<geometry::CutPoint>> hull = girth::hullOf(topology, body, explain);
  return hull.isOk() ? std::move(hull).value() : std::vector<geometry::CutPoint>();
}

bool addPlaneMotion(const MeasurementSet& set, const MeasurementDefinition& m, const Mesh& body,
                    const std::vector<geometry::CutPoint>& hull, SparseGradient& g) {
  geometry::Plane plane;
  if (hull.size() < 3 || !girthPlaneOf(set, m, body, plane)) return false;
  const SparseGradient motion = girth::movingCutGradient(set, m, girth::resolve(set, m), body,
                                                         plane, hull, girth::Part::kPlaneMotion);
  g.vertices.insert(g.vertices.end(), motion.vertices.begin(), motion.vertices.end());
  g.d.insert(g.d.end(), motion.d.begin(), motion.d.end());
  return true;
}

double planeFollowingPerimeter(const MeasurementSet& set, const MeasurementDefinition& m,
                               const Mesh& body, const std::vector<geometry::CutPoint>& hull) {
  return girth::movingCutPerimeter(set, m, girth::resolve(set, m), body, hull);
}

}  // namespace bodyfit::refine_detail
