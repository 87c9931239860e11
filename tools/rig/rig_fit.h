// The joints regressor (bodyfit/rig.h), fitted on population bodies against their exact joints.
//
// Joint j is a weighted sum of its K nearest vertices on the mean body, the weights summing to
// one: with d_n = the taps' positions minus the joint on body n (per coordinate), minimise
// Σ_n |D_n w|² + λ·tr(G)/K·|w|² subject to Σ w = 1, i.e. w ∝ (G + λ·tr(G)/K·I)⁻¹ 1 with
// G = Σ_n D_nᵀ D_n. Only left and midline joints are fitted; a right joint takes its left
// partner's weights on the mirrored vertices, and a midline joint's weights are averaged with
// their mirror image's, so a mirrored body gets exactly mirrored joints.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "bodyfit/mesh.h"

namespace bodyfit::rig {

struct RegressorData {
  const Mesh* meanBody = nullptr;                       // where taps are chosen
  Eigen::MatrixXd meanJoints;                           // J × 3, of the training bodies
  std::vector<int> mirrorBone;                          // J
  const std::vector<uint32_t>* mirrorVertex = nullptr;  // V
  std::vector<bool> leftSide;  // J: true for a left bone (right ones are mirrored)
};

struct Regressor {
  uint32_t taps = 0;
  std::vector<uint32_t> tapVertices;  // J × K
  std::vector<float> tapWeights;      // J × K
};

// The taps of every joint (J × K vertex ids), mirror-consistent as described above.
std::vector<uint32_t> chooseTaps(const RegressorData& data, uint32_t taps);

// Fits the weights for fixed taps. `positionsOf(n)` gives body n's positions (3V floats),
// `jointsOf` its exact joints (J × 3); n in [0, bodies).
template <typename Positions, typename Joints>
Regressor fitRegressor(const RegressorData& data, std::vector<uint32_t> tapVertices, uint32_t taps,
                       std::size_t bodies, Positions positionsOf, Joints jointsOf, double ridge);

// Solves one joint from its accumulated G (K × K).
Eigen::VectorXd solveTapWeights(const Eigen::MatrixXd& gram, double ridge);

}  // namespace bodyfit::rig

#include "rig/rig_fit_impl.h"
