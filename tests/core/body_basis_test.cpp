// Facts about the MakeHuman body basis (docs/makehuman.md §3, issue "Foundation"), checked on the
// basis the build imported from the npm package.
#include "bodyfit/body_basis.h"

#include <gtest/gtest.h>

#include "bodyfit/halfedge.h"
#include "core/basis_fixture.h"

namespace bodyfit {
namespace {

using testing::bodyBasis;
using testing::mirrorAsymmetry;

constexpr double kLitresPerCubicMm = 1e-6;

double height(const Mesh& m) { return boundingBox(m).size().y(); }

Mesh build(const SliderValues& values) {
  auto body = bodyBasis().build(values);
  EXPECT_TRUE(body.isOk()) << body.status().toString();
  return body.isOk() ? body.value() : Mesh{};
}

TEST(BodyBasis, TemplateIsTheMakeHumanBodyInMillimetres) {
  const Mesh t = bodyBasis().alignedTemplate();
  EXPECT_EQ(t.vertexCount(), 13380u);
  EXPECT_EQ(t.triangleCount(), 26756u);
  const BoundingBox box = boundingBox(t);
  EXPECT_NEAR(box.min.y(), 0.0, 1e-3);
  EXPECT_NEAR(box.center().x(), 0.0, 1e-3);
  EXPECT_NEAR(box.center().z(), 0.0, 1e-3);
  EXPECT_GT(height(t), 1500);  // millimetres, not decimetres
  EXPECT_LT(height(t), 1800);
}

TEST(BodyBasis, TemplateIsClosedManifoldGenusZeroOneComponent) {
  auto he = HalfedgeMesh::build(bodyBasis().templateMesh());
  ASSERT_TRUE(he.isOk()) << he.status().toString();
  EXPECT_TRUE(he.value().validate().isOk()) << he.value().validate().toString();
  EXPECT_EQ(he.value().connectedComponentCount(), 1u);
  EXPECT_EQ(he.value().eulerCharacteristic(), 2);  // genus (2 − χ) / 2 = 0
}

TEST(BodyBasis, DefaultBodyIs1659mmTallAnd54Point9Litres) {
  const Mesh body = build({});
  EXPECT_NEAR(height(body), 1659.0, 1.0);
  EXPECT_NEAR(signedVolume(body) * kLitresPerCubicMm, 54.9, 0.2);
}

TEST(BodyBasis, MirrorMapIsAnInvolutionAndTheTemplateIsSymmetric) {
  const auto& mirror = bodyBasis().mirror();
  std::size_t onMidline = 0;
  for (uint32_t i = 0; i < mirror.size(); ++i) {
    ASSERT_EQ(mirror[mirror[i]], i);
    onMidline += mirror[i] == i;
  }
  EXPECT_EQ(onMidline, 188u);  // docs/makehuman.md §3: 188 vertices on x = 0
  EXPECT_LT(mirrorAsymmetry(bodyBasis().alignedTemplate(), mirror), 0.01);
}

// Every body the sliders can make keeps the template's topology and stays mirror-symmetric:
// random bodies over the full slider ranges, and the corners of the macro sliders.
TEST(BodyBasis, EveryBodyIsClosedPositiveAndMirrorSymmetric) {
  std::vector<SliderValues> cases;
  for (unsigned seed = 1; seed <= 12; ++seed)
    cases.push_back(testing::randomSliders(bodyBasis(), seed));
  for (double g : {0.0, 1.0})
    for (double w : {0.0, 1.0})
      for (double h : {0.0, 1.0})
        cases.push_back(
            {{"gender", g}, {"weight", w}, {"height", h}, {"muscle", 1 - w}, {"age", 1.0}});
  auto he = HalfedgeMesh::build(bodyBasis().templateMesh());
  ASSERT_TRUE(he.isOk());
  for (const SliderValues& values : cases) {
    const Mesh body = build(values);
    ASSERT_EQ(body.vertexCount(), 13380u);
    EXPECT_TRUE(validateMeshData(body).isOk());
    EXPECT_NEAR(boundingBox(body).min.y(), 0.0, 1e-3);
    EXPECT_GT(signedVolume(body) * kLitresPerCubicMm, 20.0);
    EXPECT_LT(mirrorAsymmetry(body, bodyBasis().mirror()), 0.5);
  }
}

TEST(BodyBasis, WaistModifierChangesTheWaistButNotHeadOrFeet) {
  const Mesh base = build({});
  for (double v : {-1.0, 1.0}) {
    const Mesh body = build({{"measure-waist", v}});
    double waistMove = 0, headMove = 0, feetMove = 0;
    for (std::size_t i = 0; i < base.vertexCount(); ++i) {
      const double y = base.vertex(i).y();
      const double d = (body.vertex(i) - base.vertex(i)).norm();
      if (y > 1450)
        headMove = std::max(headMove, d);
      else if (y < 150)
        feetMove = std::max(feetMove, d);
      else if (y > 900 && y < 1100)
        waistMove = std::max(waistMove, d);
    }
    EXPECT_GT(waistMove, 10.0) << "measure-waist " << v;
    EXPECT_LT(headMove, 0.05) << "measure-waist " << v;
    EXPECT_LT(feetMove, 0.05) << "measure-waist " << v;
  }
}

TEST(BodyBasis, SliderErrorsNameTheSliderAndTheRange) {
  auto unknown = bodyBasis().build({{"wasit", 0.2}});
  ASSERT_FALSE(unknown.isOk());
  EXPECT_EQ(unknown.status().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(unknown.status().message().find("'wasit'"), std::string::npos);
  EXPECT_NE(unknown.status().message().find("measure-waist [-1, 1]"), std::string::npos);

  auto range = bodyBasis().build({{"height", 1.5}});
  ASSERT_FALSE(range.isOk());
  EXPECT_NE(range.status().message().find("'height' = 1.5"), std::string::npos);
  EXPECT_NE(range.status().message().find("[0, 1]"), std::string::npos);

  EXPECT_FALSE(bodyBasis().build({{"measure-waist", std::nan("")}}).isOk());
  EXPECT_FALSE(bodyBasis().build({{"measure-waist", -1.0001}}).isOk());
  auto race = bodyBasis().build({{"african", 0.0}, {"asian", 0.0}, {"caucasian", 0.0}});
  ASSERT_FALSE(race.isOk());
  EXPECT_NE(race.status().message().find("african"), std::string::npos);
}

TEST(BodyBasis, SlidersCoverTheBodyGroupsWithLeftAndRightMerged) {
  std::map<std::string, int> groups;
  for (const SliderInfo& s : bodyBasis().sliders()) {
    groups[s.group]++;
    EXPECT_NE(s.name.rfind("l-", 0), 0u) << s.name;
    EXPECT_NE(s.name.rfind("r-", 0), 0u) << s.name;
  }
  EXPECT_EQ(groups["measure"], 20);
  EXPECT_EQ(groups["macro"], 6);
  EXPECT_EQ(groups["ethnicity"], 3);
  for (const char* g :
       {"torso", "hip", "stomach", "buttocks", "pelvis", "legs", "armslegs", "neck", "breast"})
    EXPECT_GT(groups[g], 0) << g;
}

TEST(BodyBasis, MacroFactorsFollowMakeHumansRules) {
  const std::vector<std::string> names = {"young",
                                          "old",
                                          "child",
                                          "baby",
                                          "male",
                                          "female",
                                          "maxweight",
                                          "minweight",
                                          "averageweight",
                                          "african",
                                          "idealproportions",
                                          "measure-waist:incr",
                                          "measure-waist:decr"};
  auto at = [&](std::map<std::string, double> s) {
    for (const char* k : {"gender", "age", "muscle", "weight", "height", "proportions",
                          "breastsize", "breastfirmness"})
      s.emplace(k, 0.5);
    for (const char* k : {"african", "asian", "caucasian"}) s.emplace(k, 1.0 / 3);
    s.emplace("measure-waist", 0.0);
    auto v = evaluateFactors(names, s);
    EXPECT_TRUE(v.isOk());
    return v.value();
  };
  auto d = at({});
  EXPECT_DOUBLE_EQ(d[0], 1.0);  // age 0.5 = 25 years: young
  EXPECT_DOUBLE_EQ(d[1], 0.0);
  EXPECT_DOUBLE_EQ(d[4], 0.5);
  EXPECT_DOUBLE_EQ(d[8], 1.0);
  EXPECT_NEAR(d[9], 1.0 / 3, 1e-12);
  auto old = at({{"age", 0.75},
                 {"gender", 1.0},
                 {"weight", 0.8},
                 {"african", 1.0},
                 {"asian", 1.0},
                 {"caucasian", 2.0},
                 {"measure-waist", -0.4},
                 {"proportions", 1.0}});
  EXPECT_DOUBLE_EQ(old[0], 0.5);
  EXPECT_DOUBLE_EQ(old[1], 0.5);
  EXPECT_DOUBLE_EQ(old[4], 1.0);
  EXPECT_DOUBLE_EQ(old[5], 0.0);
  EXPECT_NEAR(old[6], 0.6, 1e-12);
  EXPECT_DOUBLE_EQ(old[7], 0.0);
  EXPECT_NEAR(old[8], 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(old[9], 0.25);
  EXPECT_DOUBLE_EQ(old[10], 1.0);
  EXPECT_DOUBLE_EQ(old[11], 0.0);
  EXPECT_DOUBLE_EQ(old[12], 0.4);
  auto teen = at({{"age", 0.25}});
  EXPECT_NEAR(teen[0], 0.2, 1e-12);
  EXPECT_NEAR(teen[2], 0.8, 1e-3);
  EXPECT_DOUBLE_EQ(teen[3], 0.0);
  EXPECT_FALSE(evaluateFactors({"purple"}, {}).isOk());
}

TEST(BodyBasis, BytesRoundTripAndBadBytesAreTypedErrors) {
  const std::vector<uint8_t> bytes = bodyBasis().toBytes();
  auto again = BodyBasis::fromBytes(bytes.data(), bytes.size());
  ASSERT_TRUE(again.isOk()) << again.status().toString();
  EXPECT_EQ(again.value().toBytes(), bytes);

  for (std::size_t n :
       {std::size_t{0}, std::size_t{8}, std::size_t{40}, bytes.size() / 2, bytes.size() - 1}) {
    auto r = BodyBasis::fromBytes(bytes.data(), n);
    ASSERT_FALSE(r.isOk()) << n;
    EXPECT_EQ(r.status().code(), ErrorCode::kModelFormat);
  }
  std::vector<uint8_t> bad = bytes;
  bad[0] = 'X';
  EXPECT_EQ(BodyBasis::fromBytes(bad.data(), bad.size()).status().code(), ErrorCode::kModelFormat);
  bad = bytes;
  bad[8] = 7;
  EXPECT_EQ(BodyBasis::fromBytes(bad.data(), bad.size()).status().code(), ErrorCode::kModelVersion);
  bad = bytes;
  bad[bytes.size() / 2] ^= 1;
  auto corrupt = BodyBasis::fromBytes(bad.data(), bad.size());
  EXPECT_EQ(corrupt.status().code(), ErrorCode::kModelFormat);
  EXPECT_NE(corrupt.status().message().find("checksum"), std::string::npos);
}

}  // namespace
}  // namespace bodyfit
