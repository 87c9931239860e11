// Self-intersection gate for generated bodies (POPULATION.md pitfall 6: the heaviest bodies fold
// the pubic region under the belly and push the thighs through each other).
//
// Four checks, each counted:
//   flipped      triangles whose normal turned more than 90° from the template's (a fold);
//   midline      left-leg vertices (template x > 0, below the crotch) that crossed to x < 0: the
//                thighs pass through each other (bodies are mirror-symmetric, so the right leg
//                crosses as far the other way);
//   armInside    arm vertices inside the rest of the body: a ray from the vertex straight out
//                sideways (away from the midline) whose first hit on a non-arm triangle leaves
//                the body through it (the hit triangle faces along the ray);
//   intersecting pairs of triangles that share no vertex and intersect, found with a uniform
//                grid (cells of about two edge lengths) and edge–triangle tests: the real test,
//                the others say where and why.
// The head, feet and hands are left out (MakeHuman's toes, nostrils and ears touch or fold on the
// default body already; they are not body shape).
// Cost on the 26,756-triangle body: see the population report (tools/population/README or the
// `bodyfit population` output); the grid test dominates.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "bodyfit/measure.h"
#include "bodyfit/mesh.h"
#include "bodyfit/status.h"

namespace bodyfit::population {

struct SelfIntersectionReport {
  std::size_t flipped = 0;
  std::size_t midline = 0;
  std::size_t armInside = 0;
  std::size_t intersecting = 0;  // triangle pairs
  bool any() const { return flipped + midline + armInside + intersecting > 0; }
};

class SelfIntersectionChecker {
 public:
  // Uses the measurement set's arm vertices and its landmarks neck_front, ankle_narrow_l and
  // stylion_l (to leave out the head, feet and hands: see the .cpp). InvalidArgument when the
  // template has no triangles, an arm id is out of range, a landmark is missing or the template
  // has no midline (x = 0) vertices to find the crotch from.
  static Result<SelfIntersectionChecker> create(const Mesh& templateMesh,
                                                const MeasurementSet& set);

  // Precondition: `body` has the template's topology.
  SelfIntersectionReport check(const Mesh& body) const;

  // Only the grid triangle–triangle test (pairs sharing no vertex), for any triangle mesh.
  static std::size_t intersectingPairs(const Mesh& mesh);

 private:
  SelfIntersectionChecker() = default;
  std::vector<Eigen::Vector3d> templateNormals_;  // per triangle, unit (or zero)
  std::vector<uint32_t> leftLeg_;                 // vertex ids
  std::vector<uint32_t> armProbes_;               // arm vertices not on the arm/torso seam
  std::vector<bool> armTriangle_;                 // triangles with an arm vertex
  std::vector<bool> ignoredTriangle_;             // head, feet, hands: not checked
  static std::size_t countIntersectingPairs(const Mesh& mesh, const std::vector<bool>* ignored);
};

}  // namespace bodyfit::population
