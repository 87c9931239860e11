// The body basis derivatives (body_jacobian.h) against the basis itself and finite differences.
#include "bodyfit/body_jacobian.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/basis_fixture.h"
#include "io/file_io.h"

namespace bodyfit {
namespace {

using testing::bodyBasis;

const BodyJacobian& jacobian() {
  static const BodyJacobian jac = [] {
    auto j = BodyJacobian::create(bodyBasis());
    if (!j.isOk()) {
      ADD_FAILURE() << j.status().toString();
      std::abort();
    }
    return std::move(j).value();
  }();
  return jac;
}

const Measurer& measurer() {
  static const Measurer m = [] {
    auto text = io::readTextFile(std::string(BODYFIT_DATA_DIR) + "/measurements.json");
    auto set = MeasurementSet::fromJson(text.isOk() ? text.value() : "");
    auto created =
        Measurer::create(bodyBasis().templateMesh(), set.isOk() ? set.value() : MeasurementSet{});
    if (!created.isOk()) {
      ADD_FAILURE() << created.status().toString();
      std::abort();
    }
    return std::move(created).value();
  }();
  return m;
}

std::vector<double> sliders(const SliderValues& values) {
  auto v = jacobian().sliderVector(values);
  EXPECT_TRUE(v.isOk()) << v.status().toString();
  return v.isOk() ? v.value() : std::vector<double>(jacobian().sliderCount(), 0.0);
}

std::vector<double> basisWeights(const std::vector<double>& s) {
  auto w = bodyBasis().targetWeights(jacobian().sliderValues(s));
  EXPECT_TRUE(w.isOk()) << w.status().toString();
  return w.isOk() ? w.value() : std::vector<double>();
}

// A point away from every kink (macros not 0.5, modifiers not 0), female-ish, adult.
SliderValues interiorPoint() {
  return {{"gender", 0.27},
          {"age", 0.61},
          {"muscle", 0.43},
          {"weight", 0.66},
          {"height", 0.58},
          {"proportions", 0.37},
          {"breastsize", 0.71},
          {"breastfirmness", 0.44},
          {"african", 0.2},
          {"asian", 0.3},
          {"caucasian", 0.5},
          {"measure-waist", 0.21},
          {"measure-hips", -0.17},
          {"measure-upperarmlenght", 0.33},
          {"torso-scale-depth", 0.12},
          {"hip-scale-horiz", -0.09},
          {"stomach-pregnant", 0.15},
          {"upperleg", 0.18},
          {"measure-neckcirc", -0.23},
          {"measure-calf", 0.27}};
}

TEST(BodyJacobian, WeightsAndBodiesAreBitIdenticalToTheBasis) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const std::vector<double> s = sliders(testing::randomSliders(bodyBasis(), seed));
    const WeightDerivatives d = jacobian().weightDerivatives(s);
    EXPECT_EQ(d.weights, basisWeights(s));
    auto body = bodyBasis().build(jacobian().sliderValues(s));
    ASSERT_TRUE(body.isOk());
    EXPECT_EQ(jacobian().build(s).positions, body.value().positions);
  }
  // Children too (the age branch below 0.5).
  std::vector<double> s = sliders({{"age", 0.2}});
  EXPECT_EQ(jacobian().weightDerivatives(s).weights, basisWeights(s));
}

// Central differences of the basis's own weights at a point off the kinks.
TEST(BodyJacobian, WeightDerivativesMatchCentralDifferences) {
  for (const SliderValues& point : {interiorPoint(), SliderValues{{"age", 0.3}, {"gender", 0.8}}}) {
    const std::vector<double> s = sliders(point);
    const WeightDerivatives d = jacobian().weightDerivatives(s);
    const double h = 1e-6;
    for (uint32_t j = 0; j < s.size(); ++j) {
      std::vector<double> lo = s, hi = s;
      lo[j] -= h;
      hi[j] += h;
      const SliderInfo& info = bodyBasis().sliders()[j];
      // Defaults sit on kinks (macros 0.5, modifiers 0), where a central difference averages the
      // two slopes: DerivativesAtKinksAreRightHanded checks those.
      if (lo[j] < info.min || hi[j] > info.max || s[j] == info.defaultValue) continue;
      const std::vector<double> wl = basisWeights(lo), wh = basisWeights(hi);
      for (std::size_t t = 0; t < wl.size(); ++t)
        ASSERT_NEAR(d.at(t, j), (wh[t] - wl[t]) / (2 * h), 1e-6)
            << bodyBasis().targets()[t].name << " / " << info.name;
    }
  }
}

// At the kinks (the default body: macros 0.5, modifiers 0) the derivative is the right-hand one.
TEST(BodyJacobian, DerivativesAtKinksAreRightHanded) {
  const std::vector<double> s = sliders({});
  const WeightDerivatives d = jacobian().weightDerivatives(s);
  const std::vector<double> w0 = basisWeights(s);
  const double h = 1e-7;
  for (uint32_t j = 0; j < s.size(); ++j) {
    std::vector<double> hi = s;
    hi[j] += h;
    if (hi[j] > bodyBasis().sliders()[j].max) continue;
    const std::vector<double> wh = basisWeights(hi);
    for (std::size_t t = 0; t < w0.size(); ++t)
      ASSERT_NEAR(d.at(t, j), (wh[t] - w0[t]) / h, 1e-5)
          << bodyBasis().targets()[t].name << " / " << bodyBasis().sliders()[j].name;
  }
  // And the left-hand ones, against backward differences.
  for (uint32_t j = 0; j < s.size(); ++j) {
    std::vector<double> lo = s;
    lo[j] -= h;
    if (lo[j] < bodyBasis().sliders()[j].min) continue;
    const std::vector<double> wl = basisWeights(lo);
    for (std::size_t t = 0; t < w0.size(); ++t)
      ASSERT_NEAR(d.at(t, j, /*left=*/true), (w0[t] - wl[t]) / h, 1e-5)
          << bodyBasis().targets()[t].name << " / " << bodyBasis().sliders()[j].name;
  }
  // Age 0.5 is where the adult rule starts; to its left the child rule holds.
  {
    const std::vector<double> a = sliders({{"age", 0.5}, {"gender", 0.3}});
    std::vector<double> lo = a;
    const int age = jacobian().sliderIndex("age");
    lo[age] -= h;
    const WeightDerivatives da = jacobian().weightDerivatives(a);
    const std::vector<double> wa = basisWeights(a), wl = basisWeights(lo);
    for (std::size_t t = 0; t < wa.size(); ++t)
      ASSERT_NEAR(da.at(t, age, true), (wa[t] - wl[t]) / h, 1e-5) << bodyBasis().targets()[t].name;
  }
  // Named examples: at weight 0.5, ∂maxweight = 2 and ∂minweight = 0 (so a target
  // universal-…-maxweight starts to move, a …-minweight one does not).
  const int weight = jacobian().sliderIndex("weight");
  const int waist = jacobian().sliderIndex("measure-waist");
  ASSERT_GE(weight, 0);
  ASSERT_GE(waist, 0);
  for (std::size_t t = 0; t < bodyBasis().targets().size(); ++t) {
    const std::string& name = bodyBasis().targets()[t].name;
    if (name == "measure/measure-waist-increase") EXPECT_DOUBLE_EQ(d.at(t, waist), 1.0);
    if (name == "measure/measure-waist-decrease") EXPECT_DOUBLE_EQ(d.at(t, waist), 0.0);
    if (name == "measure/measure-waist-decrease") EXPECT_DOUBLE_EQ(d.at(t, waist, true), -1.0);
  }
}

TEST(BodyJacobian, VertexDerivativeMatchesDifferencesOfBodies) {
  const std::vector<double> s = sliders(interiorPoint());
  const WeightDerivatives d = jacobian().weightDerivatives(s);
  const double h = 1e-3;
  for (const char* name : {"height", "weight", "measure-waist", "upperleg", "african"}) {
    const int j = jacobian().sliderIndex(name);
    ASSERT_GE(j, 0) << name;
    const std::vector<double> dp = jacobian().vertexDerivative(d, static_cast<uint32_t>(j));
    std::vector<double> lo = s, hi = s;
    lo[j] -= h;
    hi[j] += h;
    const Mesh a = jacobian().build(lo), b = jacobian().build(hi);
    // Bodies are re-aligned; differences between vertices are translation free.
    const Eigen::Vector3d d0(dp[0], dp[1], dp[2]);
    const Eigen::Vector3d f0 = (b.vertex(0) - a.vertex(0)) / (2 * h);
    double worst = 0;
    for (std::size_t v = 0; v < a.vertexCount(); v += 7) {
      const Eigen::Vector3d fd = (b.vertex(v) - a.vertex(v)) / (2 * h) - f0;
      const Eigen::Vector3d an = Eigen::Vector3d(dp[3 * v], dp[3 * v + 1], dp[3 * v + 2]) - d0;
      worst = std::max(worst, (fd - an).norm());
    }
    // Float positions: ~1e-4 mm rounding over 2h = 2e-3 slider units.
    EXPECT_LT(worst, 0.2) << name;
  }
}

std::vector<uint32_t> freeSliders() {
  std::vector<uint32_t> free;
  for (const char* name :
       {"age", "muscle", "weight", "height", "proportions", "breastsize", "measure-waist",
        "measure-hips", "measure-upperarmlenght", "torso-scale-depth", "hip-scale-horiz",
        "stomach-pregnant", "upperleg", "measure-neckcirc", "measure-calf", "african"}) {
    const int j = jacobian().sliderIndex(name);
    EXPECT_GE(j, 0) << name;
    free.push_back(static_cast<uint32_t>(std::max(j, 0)));
  }
  return free;
}

// ∂m/∂θ (moving cut, the default) against central differences of the measurements of re-aligned
// basis bodies: the derivative of what Measurer::measure returns.
TEST(BodyJacobian, MeasurementJacobianMatchesFiniteDifferences) {
  const std::vector<double> s = sliders(interiorPoint());
  const std::vector<uint32_t> free = freeSliders();
  auto result = jacobian().measurementJacobian(measurer(), s, free);
  ASSERT_TRUE(result.isOk()) << result.status().toString();
  const MeasurementJacobian& mj = result.value();
  auto direct = measurer().measure(mj.body);
  ASSERT_TRUE(direct.isOk());
  EXPECT_EQ(mj.values, direct.value());
  const auto& defs = measurer().definitions().measurements;
  const double h = 1e-3;
  for (std::size_t k = 0; k < free.size(); ++k) {
    std::vector<double> lo = s, hi = s;
    lo[free[k]] -= h;
    hi[free[k]] += h;
    auto ma = measurer().measure(jacobian().build(lo));
    auto mb = measurer().measure(jacobian().build(hi));
    ASSERT_TRUE(ma.isOk() && mb.isOk());
    for (std::size_t i = 0; i < defs.size(); ++i) {
      const double fd = (mb.value()[i] - ma.value()[i]) / (2 * h);
      const double analytic =
          mj.jacobian(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k));
      // Float vertex positions (~1e-4 mm) over 2h; hull vertices may switch within ±h.
      EXPECT_NEAR(analytic, fd, 5e-3 * std::abs(fd) + 0.2)
          << defs[i].name << " / " << bodyBasis().sliders()[free[k]].name;
    }
  }
}

// With the frozen cut the Jacobian is the exact derivative of Measurer::frozenGirth, the function
// whose gradient measureDetailed reports; it differs from the moving cut's.
TEST(BodyJacobian, FrozenCutJacobianMatchesFrozenGirthDifferences) {
  const std::vector<double> s = sliders(interiorPoint());
  const std::vector<uint32_t> free = freeSliders();
  auto frozen =
      jacobian().measurementJacobian(measurer(), s, free, BodyJacobian::GirthGradient::kFrozenCut);
  auto moving = jacobian().measurementJacobian(measurer(), s, free);
  ASSERT_TRUE(frozen.isOk() && moving.isOk());
  const MeasurementJacobian& mj = frozen.value();
  const auto& defs = measurer().definitions().measurements;
  const double h = 1e-3;
  double largestDifference = 0;
  for (std::size_t k = 0; k < free.size(); ++k) {
    std::vector<double> lo = s, hi = s;
    lo[free[k]] -= h;
    hi[free[k]] += h;
    const Mesh a = jacobian().build(lo), b = jacobian().build(hi);
    for (std::size_t i = 0; i < defs.size(); ++i) {
      const auto row = static_cast<Eigen::Index>(i);
      const auto col = static_cast<Eigen::Index>(k);
      if (defs[i].kind != MeasurementKind::kGirth) {
        EXPECT_EQ(mj.jacobian(row, col), moving.value().jacobian(row, col)) << defs[i].name;
        continue;
      }
      auto ga = measurer().frozenGirth(mj.body, a, static_cast<int>(i));
      auto gb = measurer().frozenGirth(mj.body, b, static_cast<int>(i));
      ASSERT_TRUE(ga.isOk() && gb.isOk());
      const double fd = (gb.value() - ga.value()) / (2 * h);
      EXPECT_NEAR(mj.jacobian(row, col), fd, 2e-3 * std::abs(fd) + 0.1)
          << defs[i].name << " / " << bodyBasis().sliders()[free[k]].name;
      largestDifference = std::max(
          largestDifference, std::abs(mj.jacobian(row, col) - moving.value().jacobian(row, col)));
    }
  }
  EXPECT_GT(largestDifference, 10.0);  // mm per slider unit: the two really differ
}

}  // namespace
}  // namespace bodyfit
