#include "core/basis_fixture.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <random>

#include "io/file_io.h"

namespace bodyfit::testing {

const BodyBasis& bodyBasis() {
  static std::unique_ptr<BodyBasis> basis = [] {
    auto bytes = io::readFile(BODYFIT_BASIS_PATH);
    if (!bytes.isOk()) return std::unique_ptr<BodyBasis>();
    auto parsed = BodyBasis::fromBytes(bytes.value().data(), bytes.value().size());
    if (!parsed.isOk()) return std::unique_ptr<BodyBasis>();
    return std::make_unique<BodyBasis>(std::move(parsed).value());
  }();
  if (!basis) {
    ADD_FAILURE() << "cannot load the body basis " << BODYFIT_BASIS_PATH
                  << " (build the body_basis target)";
    std::abort();
  }
  return *basis;
}

double mirrorAsymmetry(const Mesh& body, const std::vector<uint32_t>& mirror) {
  double worst = 0;
  for (std::size_t i = 0; i < body.vertexCount(); ++i) {
    Eigen::Vector3d m = body.vertex(mirror[i]);
    m.x() = -m.x();
    worst = std::max(worst, (body.vertex(i) - m).norm());
  }
  return worst;
}

SliderValues randomSliders(const BodyBasis& basis, unsigned seed, double spread) {
  std::mt19937 rng(seed);
  SliderValues values;
  for (const SliderInfo& s : basis.sliders()) {
    const double mid = s.defaultValue;
    double lo = mid - spread * (mid - s.min), hi = mid + spread * (s.max - mid);
    if (s.name == "age") lo = std::max(lo, 0.5);  // adults: below 0.5 mixes in child targets
    values[s.name] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return values;
}

}  // namespace bodyfit::testing
