#include "bodyfit/rig.h"

#include <cmath>
#include <set>

namespace bodyfit {

int Rig::boneIndex(const std::string& name) const {
  for (std::size_t i = 0; i < boneNames.size(); ++i)
    if (boneNames[i] == name) return static_cast<int>(i);
  return -1;
}

std::string rigInconsistency(const Rig& rig, std::size_t vertexCount) {
  const std::size_t j = rig.boneCount();
  if (j == 0 || j > 255) return "rig must have 1 to 255 bones, has " + std::to_string(j);
  if (rig.parents.size() != j) return "rig parents disagree with its bone count";
  std::set<std::string> names;
  for (std::size_t b = 0; b < j; ++b) {
    if (rig.boneNames[b].empty() || !names.insert(rig.boneNames[b]).second)
      return "rig bone " + std::to_string(b) + " has an empty or repeated name";
    const int32_t p = rig.parents[b];
    if ((b == 0) != (p == -1) || (b > 0 && (p < 0 || static_cast<std::size_t>(p) >= b)))
      return "rig bone '" + rig.boneNames[b] + "' has parent " + std::to_string(p) +
             " (bone 0 is the only root; a parent comes before its children)";
  }
  if (rig.taps == 0 || rig.tapVertices.size() != j * rig.taps ||
      rig.tapWeights.size() != j * rig.taps)
    return "rig regressor is not " + std::to_string(j) + " × taps";
  for (std::size_t b = 0; b < j; ++b) {
    double sum = 0;
    for (std::size_t k = 0; k < rig.taps; ++k) {
      const std::size_t i = b * rig.taps + k;
      if (rig.tapVertices[i] >= vertexCount)
        return "rig regressor of '" + rig.boneNames[b] + "' names vertex " +
               std::to_string(rig.tapVertices[i]) +
               ", not below V = " + std::to_string(vertexCount);
      if (!std::isfinite(rig.tapWeights[i]))
        return "rig regressor of '" + rig.boneNames[b] + "' holds a non-finite weight";
      sum += rig.tapWeights[i];
    }
    if (std::abs(sum - 1) > 1e-3)
      return "rig regressor weights of '" + rig.boneNames[b] + "' sum to " + std::to_string(sum) +
             ", not 1";
  }
  if (rig.skinJoints.size() != kSkinInfluences * vertexCount ||
      rig.skinWeights.size() != kSkinInfluences * vertexCount)
    return "rig skin is not V × 4 (V = " + std::to_string(vertexCount) + ")";
  for (std::size_t v = 0; v < vertexCount; ++v) {
    unsigned sum = 0;
    for (std::size_t k = 0; k < kSkinInfluences; ++k) {
      if (rig.skinJoints[kSkinInfluences * v + k] >= j)
        return "rig skin of vertex " + std::to_string(v) + " names bone " +
               std::to_string(rig.skinJoints[kSkinInfluences * v + k]);
      sum += rig.skinWeights[kSkinInfluences * v + k];
    }
    if (sum != 255)
      return "rig skin weights of vertex " + std::to_string(v) + " sum to " + std::to_string(sum) +
             "/255, not 255";
  }
  return "";
}

std::vector<float> regressJoints(const Rig& rig, const std::vector<float>& positions) {
  std::vector<float> joints(3 * rig.boneCount(), 0.0f);
  const std::size_t vertices = positions.size() / 3;
  for (std::size_t b = 0; b < rig.boneCount(); ++b) {
    double x = 0, y = 0, z = 0;
    for (std::size_t k = 0; k < rig.taps; ++k) {
      const uint32_t v = rig.tapVertices[b * rig.taps + k];
      if (v >= vertices) return std::vector<float>(3 * rig.boneCount(), 0.0f);
      const double w = rig.tapWeights[b * rig.taps + k];
      x += w * positions[3 * v];
      y += w * positions[3 * v + 1];
      z += w * positions[3 * v + 2];
    }
    joints[3 * b] = static_cast<float>(x);
    joints[3 * b + 1] = static_cast<float>(y);
    joints[3 * b + 2] = static_cast<float>(z);
  }
  return joints;
}

}  // namespace bodyfit
