#include "rig/rig_fit.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <numeric>

namespace bodyfit::rig {

std::vector<uint32_t> chooseTaps(const RegressorData& data, uint32_t taps) {
  const std::size_t j = static_cast<std::size_t>(data.meanJoints.rows());
  const Mesh& body = *data.meanBody;
  const uint32_t v = static_cast<uint32_t>(body.vertexCount());
  std::vector<uint32_t> out(j * taps, 0);
  for (std::size_t b = 0; b < j; ++b) {
    if (!data.leftSide[b] && data.mirrorBone[b] != static_cast<int>(b)) continue;
    const Eigen::Vector3d joint = data.meanJoints.row(static_cast<Eigen::Index>(b)).transpose();
    std::vector<uint32_t> order(v);
    std::iota(order.begin(), order.end(), 0u);
    const bool midline = data.mirrorBone[b] == static_cast<int>(b);
    // On the midline a vertex and its mirror image are equally far (the body is symmetric):
    // compare distances of the pair's mean so they are taken together.
    auto distance = [&](uint32_t i) {
      if (!midline) return (body.vertex(i) - joint).squaredNorm();
      return 0.5 * ((body.vertex(i) - joint).squaredNorm() +
                    (body.vertex((*data.mirrorVertex)[i]) - joint).squaredNorm());
    };
    std::vector<double> dist(v);
    for (uint32_t i = 0; i < v; ++i) dist[i] = distance(i);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t c) {
      if (dist[a] != dist[c]) return dist[a] < dist[c];
      return std::min(a, (*data.mirrorVertex)[a]) < std::min(c, (*data.mirrorVertex)[c]);
    });
    if (midline) {  // take whole mirror pairs: the taps must be mirror-closed
      std::vector<uint32_t> chosen;
      std::vector<bool> in(v, false);
      for (uint32_t i : order) {
        if (in[i]) continue;
        const uint32_t m = (*data.mirrorVertex)[i];
        const std::size_t need = m == i ? 1 : 2;
        if (chosen.size() + need > taps) continue;
        chosen.push_back(i), in[i] = true;
        if (m != i) chosen.push_back(m), in[m] = true;
        if (chosen.size() == taps) break;
      }
      std::copy(chosen.begin(), chosen.end(), out.begin() + static_cast<std::ptrdiff_t>(b * taps));
    } else {
      for (uint32_t k = 0; k < taps; ++k) out[b * taps + k] = order[k];
      const std::size_t m = static_cast<std::size_t>(data.mirrorBone[b]);
      for (uint32_t k = 0; k < taps; ++k) out[m * taps + k] = (*data.mirrorVertex)[order[k]];
    }
  }
  return out;
}

Eigen::VectorXd solveTapWeights(const Eigen::MatrixXd& gram, double ridge) {
  const Eigen::Index k = gram.rows();
  Eigen::MatrixXd a = gram;
  a.diagonal().array() += ridge * gram.trace() / static_cast<double>(k);
  const Eigen::VectorXd w = a.ldlt().solve(Eigen::VectorXd::Ones(k));
  return w / w.sum();
}

}  // namespace bodyfit::rig
