// fitRegressor's template body (rig_fit.h).
#pragma once

#include <Eigen/Core>

namespace bodyfit::rig {

template <typename Positions, typename Joints>
Regressor fitRegressor(const RegressorData& data, std::vector<uint32_t> tapVertices, uint32_t taps,
                       std::size_t bodies, Positions positionsOf, Joints jointsOf, double ridge) {
  const std::size_t j = static_cast<std::size_t>(data.meanJoints.rows());
  std::vector<Eigen::MatrixXd> gram(j);
  std::vector<bool> fitted(j);
  for (std::size_t b = 0; b < j; ++b) {
    fitted[b] = data.leftSide[b] || data.mirrorBone[b] == static_cast<int>(b);
    if (fitted[b]) gram[b] = Eigen::MatrixXd::Zero(taps, taps);
  }
  Eigen::MatrixXd d(3, taps);
  for (std::size_t n = 0; n < bodies; ++n) {
    const std::vector<float>& p = positionsOf(n);
    const Eigen::MatrixXd joints = jointsOf(n);
    for (std::size_t b = 0; b < j; ++b) {
      if (!fitted[b]) continue;
      for (uint32_t k = 0; k < taps; ++k) {
        const uint32_t v = tapVertices[b * taps + k];
        for (int c = 0; c < 3; ++c)
          d(c, k) = p[3 * v + c] - joints(static_cast<Eigen::Index>(b), c);
      }
      gram[b].noalias() += d.transpose() * d;
    }
  }
  Regressor out;
  out.taps = taps;
  out.tapVertices = std::move(tapVertices);
  out.tapWeights.assign(j * taps, 0.0f);
  for (std::size_t b = 0; b < j; ++b) {
    if (!fitted[b]) continue;
    Eigen::VectorXd w = solveTapWeights(gram[b], ridge);
    if (data.mirrorBone[b] == static_cast<int>(b)) {  // midline: average with the mirror image
      Eigen::VectorXd sym = w;
      for (uint32_t k = 0; k < taps; ++k) {
        const uint32_t mv = (*data.mirrorVertex)[out.tapVertices[b * taps + k]];
        for (uint32_t q = 0; q < taps; ++q)
          if (out.tapVertices[b * taps + q] == mv) sym[k] = (w[k] + w[q]) / 2;
      }
      w = sym / sym.sum();
    }
    for (uint32_t k = 0; k < taps; ++k) out.tapWeights[b * taps + k] = static_cast<float>(w[k]);
    const int m = data.mirrorBone[b];
    if (m != static_cast<int>(b))
      for (uint32_t k = 0; k < taps; ++k)
        out.tapWeights[static_cast<std::size_t>(m) * taps + k] = static_cast<float>(w[k]);
  }
  return out;
}

}  // namespace bodyfit::rig
