// The self-intersection test (bodyfit/self_intersection.h) on triangles whose answer is known,
// and untangling (fit/untangle.h) on two facing sheets, one poking through the other: the fold of
// a body in miniature (a breast's underside against the chest wall).
#include "fit/untangle.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bodyfit/self_intersection.h"

namespace bodyfit {
namespace {

Mesh triangles(const std::vector<float>& positions) {
  Mesh m;
  m.positions = positions;
  for (uint32_t i = 0; i < positions.size() / 3; ++i) m.indices.push_back(i);
  return m;
}

TEST(SelfIntersection, CrossingTrianglesAreAPairSeparatedOrTouchingAtAVertexAreNot) {
  // A triangle in z = 0 and one standing through it.
  EXPECT_EQ(intersectingTrianglePairs(triangles({0, 0, 0, 4, 0, 0, 0, 4, 0,  //
                                                 1, 1, -1, 1, 1, 1, 2, 2, 1}))
                .size(),
            1u);
  // The same, lifted clear of it.
  EXPECT_EQ(intersectingTrianglePairs(triangles({0, 0, 0, 4, 0, 0, 0, 4, 0,  //
                                                 1, 1, 0.5, 1, 1, 2, 2, 2, 2}))
                .size(),
            0u);
  // Two triangles sharing a vertex never count (neighbours in a mesh).
  Mesh shared = triangles({0, 0, 0, 4, 0, 0, 0, 4, 0, 1, 1, 1, 1, 1, -1});
  shared.indices = {0, 1, 2, 0, 3, 4};
  EXPECT_TRUE(intersectingTrianglePairs(shared).empty());
  // Ignored triangles: a pair of two ignored ones is skipped, one ignored one is still tested.
  const Mesh crossing = triangles({0, 0, 0, 4, 0, 0, 0, 4, 0, 1, 1, -1, 1, 1, 1, 2, 2, 1});
  const std::vector<bool> both = {true, true}, one = {true, false};
  EXPECT_TRUE(intersectingTrianglePairs(crossing, &both).empty());
  EXPECT_EQ(intersectingTrianglePairs(crossing, &one).size(), 1u);
  // Among a subset: only pairs of two listed triangles.
  EXPECT_EQ(intersectingTrianglePairsAmong(crossing, {0, 1}).size(), 1u);
  EXPECT_TRUE(intersectingTrianglePairsAmong(crossing, {1}).empty());
}

// Two n × n grids of 10 mm squares: the lower one at z = 0 facing up, the upper one at z = gap
// facing down (towards each other, as the two sides of a fold).
Mesh facingSheets(int n, double gap) {
  Mesh m;
  for (int sheet = 0; sheet < 2; ++sheet)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        m.positions.push_back(static_cast<float>(10 * i));
        m.positions.push_back(static_cast<float>(10 * j));
        m.positions.push_back(static_cast<float>(sheet * gap));
      }
  const uint32_t row = static_cast<uint32_t>(n + 1), base = row * row;
  for (uint32_t sheet = 0; sheet < 2; ++sheet)
    for (uint32_t j = 0; j < static_cast<uint32_t>(n); ++j)
      for (uint32_t i = 0; i < static_cast<uint32_t>(n); ++i) {
        const uint32_t a = sheet * base + j * row + i, b = a + 1, c = a + row, d = c + 1;
        if (sheet == 0)
          m.indices.insert(m.indices.end(), {a, b, d, a, d, c});  // normal +z
        else
          m.indices.insert(m.indices.end(), {a, d, b, a, c, d});  // normal −z
      }
  return m;
}

TEST(Untangle, PushesABumpBackThroughTheFacingSheetSmoothlyAndLeavesTheRest) {
  constexpr int kN = 12;
  constexpr double kGap = 3;
  Mesh body = facingSheets(kN, kGap);
  const Mesh flat = body;
  // A bump in the lower sheet: the 2 × 2 centre vertices 1.5 mm through the upper sheet.
  for (int j = kN / 2 - 1; j <= kN / 2; ++j)
    for (int i = kN / 2 - 1; i <= kN / 2; ++i)
      body.positions[3 * (j * (kN + 1) + i) + 2] = static_cast<float>(kGap + 1.5);
  const std::size_t before = intersectingTrianglePairs(body).size();
  ASSERT_GT(before, 0u);

  const fit::Untangler untangler(flat, std::vector<bool>(flat.triangleCount(), false));
  const fit::UntangleReport r = untangler.untangle(body);
  EXPECT_EQ(r.pairsBefore, before);
  EXPECT_EQ(r.pairsAfter, 0u);
  EXPECT_EQ(intersectingTrianglePairs(body).size(), 0u);
  // Moves of the order of the overlap, not more; the sheets' borders, 5 squares from the bump,
  // hardly move (the push fades over a few rings around it).
  EXPECT_GT(r.maxMoveMm, 0.5);
  EXPECT_LT(r.maxMoveMm, 4.0);
  for (std::size_t v = 0; v < body.vertexCount(); ++v) {
    const int local = static_cast<int>(v % ((kN + 1) * (kN + 1)));
    const int i = local % (kN + 1), j = local / (kN + 1);
    if (i == 0 || j == 0 || i == kN || j == kN)
      EXPECT_LT((body.vertex(v) - flat.vertex(v)).norm(), 0.1) << v;
  }
  for (float x : body.positions) EXPECT_TRUE(std::isfinite(x));
}

TEST(Untangle, ABodyWithoutCrossingsIsLeftBitForBit) {
  Mesh body = facingSheets(8, 3);
  const Mesh copy = body;
  const fit::Untangler untangler(body, std::vector<bool>(body.triangleCount(), false));
  const fit::UntangleReport r = untangler.untangle(body);
  EXPECT_EQ(r.pairsBefore, 0u);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(body.positions, copy.positions);
}

}  // namespace
}  // namespace bodyfit
