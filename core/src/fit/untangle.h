// Untangling: where a body passes through itself (a breast into the chest wall, the folds behind
// the armpits, the thighs), push the two sheets apart. The population's bodies have no such
// intersections (tools/population drops them), but the model's linear span does not know about
// contact: stage 1 and stage 2 move a fold's two sides independently and can cross them by a
// millimetre or two (eval: 7 of 200 held-out female bodies). Measurements are taken afterwards.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "bodyfit/mesh.h"

namespace bodyfit::fit {

struct UntangleOptions {
  int maxIterations = 60;
  double clearanceMm = 1.0;  // left between the sheets
  int smoothingRings = 6;    // the push fades over this many edge rings around it
};

struct UntangleReport {
  std::size_t pairsBefore = 0, pairsAfter = 0;  // intersecting triangle pairs
  int iterations = 0;
  double maxMoveMm = 0;  // largest total displacement of a vertex
};

class Untangler {
 public:
  // `exemptTriangles`: one flag per triangle of the template, left out of the test (see
  // contactExemptVertices in bodyfit/measure.h).
  Untangler(const Mesh& templateMesh, std::vector<bool> exemptTriangles);

  // Pushes the intersecting sheets of `body` (the template's topology) apart in place. Each
  // iteration moves every vertex of an intersecting triangle that lies behind the other
  // triangle's plane out along that plane's normal, half the depth plus the clearance (the other
  // sheet takes the other half), and fades the move over the surrounding rings so the surface
  // stays smooth; then tests again.
  UntangleReport untangle(Mesh& body, const UntangleOptions& options = {}) const;

  // Intersecting triangle pairs of `body` among the tested triangles (what untangle counts).
  std::size_t countPairs(const Mesh& body) const;

 private:
  // One step's move of every vertex for these crossing pairs, faded over the rings around them.
  std::vector<Eigen::Vector3d> pushApart(const Mesh& body,
                                         const std::vector<std::pair<uint32_t, uint32_t>>& pairs,
                                         const UntangleOptions& options) const;

  // Vertices sharing an edge with v: neighbours_[neighbourStart_[v] .. neighbourStart_[v + 1]).
  std::vector<uint32_t> neighbourStart_, neighbours_;
  // The triangles tested: those with a vertex outside the head, hands and feet (27 % of the
  // body's). Contact between a tested and an exempt triangle (a hand on the hip) is not untangled.
  std::vector<uint32_t> checked_;
};

}  // namespace bodyfit::fit
