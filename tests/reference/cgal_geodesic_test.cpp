// An independent reference for the surface paths: CGAL's Surface_mesh_shortest_path (exact
// geodesic distances, Xin and Wang's algorithm) against shortestSurfacePath, between the arm
// landmarks arm_length runs through and across the torso, on the default body and on random
// bodies. CGAL's distance is exact on the mesh, so ours may only be longer, and by little.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_shortest_path.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "bodyfit/measure.h"
#include "bodyfit/shortest_path.h"
#include "core/basis_fixture.h"
#include "io/file_io.h"
#include "reference/cgal_mesh.h"

namespace bodyfit {
namespace {

using reference::CgalMesh;
using reference::Kernel;
using reference::toCgal;
using Traits = CGAL::Surface_mesh_shortest_path_traits<Kernel, CgalMesh>;
using CgalShortestPath = CGAL::Surface_mesh_shortest_path<Traits>;

// Ours may exceed the exact geodesic by this fraction (the Steiner graph's detour, after sliding):
// along a limb, and across the torso, where two nearly equally short corridors (over or under a
// fold) can leave ours in the longer one (measured: up to 0.79 %, nipple to back waist).
constexpr double kLimbTolerance = 0.002, kTorsoTolerance = 0.01;

uint32_t landmarkVertex(const MeasurementSet& set, const std::string& name) {
  for (const Landmark& l : set.landmarks)
    if (l.name == name) return l.vertices.front();
  ADD_FAILURE() << "no landmark " << name;
  return 0;
}

TEST(CgalGeodesic, SurfacePathsMatchExactGeodesics) {
  auto text = io::readTextFile(BODYFIT_DATA_DIR "/measurements.json");
  ASSERT_TRUE(text.isOk());
  auto set = MeasurementSet::fromJson(text.value());
  ASSERT_TRUE(set.isOk()) << set.status().toString();
  struct Source {
    const char* from;
    std::vector<const char*> to;
    double tolerance;
  };
  const Source sources[] = {{"acromion_l", {"radiale_l", "stylion_l"}, kLimbTolerance},
                            {"radiale_l", {"stylion_l", "sleeve_end_l"}, kLimbTolerance},
                            {"nipple_l", {"back_waist", "acromion_r"}, kTorsoTolerance}};
  double worstLimb = 0, worstTorso = 0;
  for (unsigned seed : {0u, 1u, 2u}) {
    const BodyBasis& basis = testing::bodyBasis();
    auto body = basis.build(seed == 0 ? SliderValues{} : testing::randomSliders(basis, seed));
    ASSERT_TRUE(body.isOk()) << body.status().toString();
    const CgalMesh cgal = toCgal(body.value());
    for (const Source& source : sources) {
      const uint32_t from = landmarkVertex(set.value(), source.from);
      CgalShortestPath exact(cgal);
      exact.add_source_point(CgalMesh::Vertex_index(from));
      for (const char* target : source.to) {
        const uint32_t to = landmarkVertex(set.value(), target);
        const double reference =
            exact.shortest_distance_to_source_points(CgalMesh::Vertex_index(to)).first;
        auto ours = shortestSurfacePath(body.value(), from, to);
        ASSERT_TRUE(ours.isOk()) << ours.status().toString();
        const double length = pathLength(ours.value(), body.value());
        const std::string what =
            std::string(source.from) + " -> " + target + ", body " + std::to_string(seed);
        EXPECT_GE(length, reference * (1 - 1e-9)) << what;
        EXPECT_LE(length, reference * (1 + source.tolerance)) << what;
        double& worst = source.tolerance == kLimbTolerance ? worstLimb : worstTorso;
        worst = std::max(worst, length / reference - 1);
      }
    }
  }
  std::printf(
      "surface paths vs CGAL's exact geodesics: at most %.4f %% (limb) / %.4f %% (torso) "
      "longer\n",
      100 * worstLimb, 100 * worstTorso);
}

}  // namespace
}  // namespace bodyfit
