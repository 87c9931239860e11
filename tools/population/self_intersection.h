// Self-intersection gate for generated bodies (docs/population.md §3, pitfall 6: the heaviest
// bodies fold the pubic region under the belly and push the thighs through each other).
//
// Four checks, each counted:
//   flipped      triangles whose normal turned more than 90° from the template's (a fold);
//   midline      left-side vertices (template x > 0.5 mm: thighs, buttocks, torso) that crossed
//                to x < 0, and how far: the two halves pass through each other (bodies are
//                mirror-symmetric, so the right side crosses as far the other way). Every
//                intersection between left and right (thighs, the natal cleft) shows here with
//                its depth;
//   armInside    arm vertices inside the rest of the body: a ray from the vertex straight out
//                sideways (away from the midline) whose first hit on a non-arm triangle leaves
//                the body through it (the hit triangle faces along the ray);
//   intersecting pairs of triangles that share no vertex and intersect, found with a uniform
//                grid (cells of about two edge lengths) and edge–triangle tests: the real test,
//                the others say where and why. Pairs with both triangles on one side of the
//                midline (breast into torso, folds behind the armpit) are counted apart from
//                left–right ones, whose depth the midline check measures, and from folds
//                inside the natal cleft (both triangles within 40 mm of the template's midline
//                behind the crotch), where the buttocks touch: contact, like the thighs.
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
  std::size_t midline = 0;    // left-side vertices at x < 0
  double midlineDepthMm = 0;  // how far the deepest one crossed (the overlap is twice that)
  std::size_t armInside = 0;
  std::size_t intersecting = 0;   // triangle pairs, all
  std::size_t sameSidePairs = 0;  // of which both triangles lie on one side of the midline
  std::size_t cleftPairs =
      0;  // of which both lie in the natal cleft (contact; not in sameSidePairs)
  bool any() const { return flipped + midline + armInside + intersecting > 0; }
  // Where (filled when asked for): flipped triangles, crossing leg vertices, arm vertices
  // inside, intersecting triangle pairs.
  std::vector<uint32_t> flippedTriangles, midlineVertices, armInsideVertices;
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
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
  // With `where`, the report lists the offending elements too.
  SelfIntersectionReport check(const Mesh& body, bool where = false) const;

  // Only the grid triangle–triangle test (pairs sharing no vertex), for any triangle mesh.
  static std::size_t intersectingPairs(const Mesh& mesh);

 private:
  SelfIntersectionChecker() = default;
  std::vector<Eigen::Vector3d> templateNormals_;  // per triangle, unit (or zero)
  std::vector<uint32_t> leftSide_;                // vertex ids
  std::vector<uint32_t> armProbes_;               // arm vertices not on the arm/torso seam
  std::vector<bool> armTriangle_;                 // triangles with an arm vertex
  std::vector<bool> ignoredTriangle_;             // head, feet, hands: not checked
  std::vector<bool> leftTriangle_;                // template centroid at x > 0
  std::vector<bool> cleftTriangle_;               // in the natal cleft
};

}  // namespace bodyfit::population
