// The avatar rig a shape model may carry (docs/rigging.md): a humanoid skeleton whose bones are
// named after VRM 1.0's humanoid bones, a sparse regressor from body vertices to the skeleton's
// joints, and linear-blend skin weights.
//
//   joint_j = Σ_k tapWeights[j][k] · vertex(tapVertices[j][k])     (Σ_k tapWeights[j][k] = 1)
//
// The taps of a joint sum to one, so translating a body translates its joints; the regressor is
// fitted on the population's bodies against MakeHuman's own joints (tools/rig), and being local
// (the vertices near the joint) it holds off the PCA span too, for stage-2 refined bodies.
// Skin: 4 influences per vertex, joint indices into the bones, weights in 1/255 summing to 255.
// Bind pose: the rest pose of the body (MakeHuman's A-pose) with every bone's rotation identity,
// so a bone's bind transform is the translation to its joint.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "bodyfit/mesh.h"

namespace bodyfit {

inline constexpr uint32_t kRigVersion = 1;
inline constexpr std::size_t kSkinInfluences = 4;

struct Rig {
  std::vector<std::string> boneNames;  // VRM humanoid names ("hips", "leftUpperArm", ...)
  std::vector<int32_t> parents;        // index of the parent bone, −1 for the root (hips)
  uint32_t taps = 0;                   // K: vertices per joint
  std::vector<uint32_t> tapVertices;   // J × K
  std::vector<float> tapWeights;       // J × K
  std::vector<uint8_t> skinJoints;     // V × 4
  std::vector<uint8_t> skinWeights;    // V × 4, each vertex's sum 255

  std::size_t boneCount() const { return boneNames.size(); }
  // Index of a bone by name, or −1.
  int boneIndex(const std::string& name) const;
};

// Why `rig` is not a consistent rig for `vertexCount` vertices (empty when it is): sizes, a parent
// that is not an earlier bone (parents come first, one root), names empty or repeated, taps out
// of range or not summing to one within 1e-3, skin joints out of range, skin weights not summing
// to 255.
std::string rigInconsistency(const Rig& rig, std::size_t vertexCount);

// The joints of a body with the rig's topology: 3 per bone (x, y, z in the body's units).
// Precondition: body.vertexCount() is the rig's vertex count (checked by rigInconsistency when the
// model was made; positions outside are not read: joints of a shorter mesh are zero).
std::vector<float> regressJoints(const Rig& rig, const std::vector<float>& positions);

}  // namespace bodyfit
