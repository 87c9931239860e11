// Where a body's self-contact is not body shape (bodyfit/measure.h): the anatomy the
// self-intersection checks leave out, placed by the definitions' landmarks.
#include <string>

#include "bodyfit/measure.h"

namespace bodyfit {

Result<std::vector<bool>> contactExemptVertices(const Mesh& templateMesh,
                                                const MeasurementSet& set) {
  const std::size_t n = templateMesh.vertexCount();
  std::vector<bool> arm(n, false);
  for (uint32_t v : set.armVertices) {
    if (v >= n)
      return Status(ErrorCode::kInvalidArgument,
                    "self-intersection: arm vertex " + std::to_string(v) + " out of range");
    arm[v] = true;
  }
  auto landmarkY = [&](const char* name, double& y) {
    const Landmark* l = set.findLandmark(name);
    if (l) y = landmarkPoint(*l, templateMesh).y();
    return l != nullptr;
  };
  double headY = 0, footY = 0, handY = 0;
  if (!landmarkY("neck_front", headY) || !landmarkY("ankle_narrow_l", footY) ||
      !landmarkY("stylion_l", handY))
    return Status(ErrorCode::kInvalidArgument,
                  "self-intersection: the measurement set lacks neck_front / ankle_narrow_l / "
                  "stylion_l");
  std::vector<bool> exempt(n, false);
  for (std::size_t v = 0; v < n; ++v) {
    const double y = templateMesh.vertex(v).y();
    exempt[v] = y > headY || y < footY || (arm[v] && y < handY);
  }
  return exempt;
}

}  // namespace bodyfit
