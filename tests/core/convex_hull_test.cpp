// orient2d against exact integer arithmetic (including the inputs where plain double evaluation
// gets the sign wrong, and exponents at both ends of the double range), and convexHull against
// brute force on random, collinear, duplicated, gridded and nearly collinear points.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "geometry/plane_cut.h"

namespace bodyfit {
namespace {

using Eigen::Vector2d;
using geometry::convexHull;
using geometry::orient2d;

using Int = __int128;

int sign(Int x) { return (x > 0) - (x < 0); }

// Exact orientation of integer points (|coordinates| < 2^60, so every product fits 128 bits).
int exactOrient(int64_t ax, int64_t ay, int64_t bx, int64_t by, int64_t cx, int64_t cy) {
  return sign(Int(ax - cx) * Int(by - cy) - Int(ay - cy) * Int(bx - cx));
}

int naiveOrient(const Vector2d& a, const Vector2d& b, const Vector2d& c) {
  const double det = (a.x() - c.x()) * (b.y() - c.y()) - (a.y() - c.y()) * (b.x() - c.x());
  return (det > 0) - (det < 0);
}

// --- orient2d ---------------------------------------------------------------------------------

TEST(Orient2d, SignsOfSimpleTriangles) {
  EXPECT_EQ(orient2d({0, 0}, {1, 0}, {0, 1}), 1);
  EXPECT_EQ(orient2d({0, 0}, {0, 1}, {1, 0}), -1);
  EXPECT_EQ(orient2d({0, 0}, {1, 1}, {2, 2}), 0);
  EXPECT_EQ(orient2d({0, 0}, {1, 1}, {3, 3}), 0);
  EXPECT_EQ(orient2d({1, 2}, {1, 2}, {5, -7}), 0);
  EXPECT_EQ(orient2d({1, 2}, {1, 2}, {1, 2}), 0);
  EXPECT_EQ(orient2d({0.1, 0.1}, {0.2, 0.2}, {0.3, 0.3}),
            orient2d({0.3, 0.3}, {0.1, 0.1}, {0.2, 0.2}));
}

TEST(Orient2d, MatchesExactIntegerArithmeticOnNearlyCollinearPoints) {
  // c = a + λ(b − a) rounded to integers, plus a tiny offset: collinear or within a few units of
  // the line through points 2^52 apart, where doubles lose the sign of the determinant.
  std::mt19937_64 rng(1);
  // |a|, |b| <= 2^50 keeps c below 2^53, so every input is an exact double.
  const int64_t range = int64_t{1} << 50;
  std::uniform_int_distribution<int64_t> coordinate(-range, range);
  std::uniform_real_distribution<double> lambda(-2, 3);
  std::uniform_int_distribution<int> offset(-2, 2);
  int naiveWrong = 0;
  for (int trial = 0; trial < 200000; ++trial) {
    const int64_t ax = coordinate(rng), ay = coordinate(rng);
    const int64_t bx = coordinate(rng), by = coordinate(rng);
    const double l = lambda(rng);
    const auto cx = static_cast<int64_t>(std::llround(ax + l * double(bx - ax))) + offset(rng);
    const auto cy = static_cast<int64_t>(std::llround(ay + l * double(by - ay))) + offset(rng);
    const Vector2d a(static_cast<double>(ax), static_cast<double>(ay));
    const Vector2d b(static_cast<double>(bx), static_cast<double>(by));
    const Vector2d c(static_cast<double>(cx), static_cast<double>(cy));
    ASSERT_EQ(static_cast<int64_t>(c.x()), cx);  // inputs are exact doubles
    ASSERT_EQ(static_cast<int64_t>(c.y()), cy);
    const int expected = exactOrient(ax, ay, bx, by, cx, cy);
    ASSERT_EQ(orient2d(a, b, c), expected) << trial;
    // The same points scaled into [−1, 1] (by a power of two: exact) keep their orientation.
    const double s = 0x1p-52;
    ASSERT_EQ(orient2d(s * a, s * b, s * c), expected) << trial;
    naiveWrong += naiveOrient(a, b, c) != expected;
  }
  // The test is only worth something if the plain formula fails on some of these.
  EXPECT_GT(naiveWrong, 100);
}

TEST(Orient2d, ClassicPerturbationsOfOneHalf) {
  // Kettner et al., "Classroom examples of robustness problems in geometric computations": p on
  // a 2^-53 grid around (0.5, 0.5), q = (12, 12), r = (24, 24). Exactly, orient(p, q, r) =
  // 12·(p.y − p.x) = 12·2^-53·(j − i), whose sign naive evaluation gets wrong on much of the grid.
  const Vector2d q(12, 12), r(24, 24);
  int naiveWrong = 0;
  for (int i = 0; i < 256; ++i) {
    for (int j = 0; j < 256; ++j) {
      const Vector2d p(0.5 + i * 0x1p-53, 0.5 + j * 0x1p-53);
      const int expected = (j > i) - (j < i);
      ASSERT_EQ(orient2d(p, q, r), expected) << i << ", " << j;
      ASSERT_EQ(orient2d(q, r, p), expected);
      ASSERT_EQ(orient2d(r, q, p), -expected);
      naiveWrong += naiveOrient(p, q, r) != expected;
    }
  }
  EXPECT_GT(naiveWrong, 1000);
}

TEST(Orient2d, IsExactAtBothEndsOfTheExponentRange) {
  // Scaling x by 2^m and y by 2^n multiplies the determinant by 2^(m + n) > 0: the sign must not
  // change, even where products underflow to subnormals or overflow to infinity.
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<int64_t> coordinate(-(1 << 20), 1 << 20);
  std::uniform_int_distribution<int> offset(-1, 1);
  const std::vector<std::pair<int, int>> scales = {{-1054, -1054}, {-1054, 0},    {-600, -500},
                                                   {1000, 1000},   {1000, -1054}, {-1054, 1003},
                                                   {500, 500},     {-500, 490}};
  for (int trial = 0; trial < 20000; ++trial) {
    const int64_t ax = coordinate(rng), ay = coordinate(rng), bx = coordinate(rng),
                  by = coordinate(rng);
    const int64_t k = offset(rng) + 2;
    const int64_t cx = ax + k * (bx - ax) + offset(rng), cy = ay + k * (by - ay) + offset(rng);
    if (std::abs(cx) >= (1 << 21) || std::abs(cy) >= (1 << 21)) continue;
    const int expected = exactOrient(ax, ay, bx, by, cx, cy);
    for (const auto& scale : scales) {
      const int m = scale.first, n = scale.second;  // (C++17 lambdas cannot capture bindings)
      auto at = [&](int64_t x, int64_t y) {
        return Vector2d(std::ldexp(double(x), m), std::ldexp(double(y), n));
      };
      ASSERT_EQ(orient2d(at(ax, ay), at(bx, by), at(cx, cy)), expected)
          << trial << " at 2^" << m << ", 2^" << n;
    }
  }
  // Hand-made extremes: the smallest subnormal, and differences that overflow.
  const double tiny = 0x1p-1074, huge = 1e308;
  EXPECT_EQ(orient2d({0, 0}, {tiny, 0}, {0, tiny}), 1);
  EXPECT_EQ(orient2d({0, 0}, {0, tiny}, {tiny, 0}), -1);
  EXPECT_EQ(orient2d({tiny, tiny}, {2 * tiny, 2 * tiny}, {3 * tiny, 3 * tiny}), 0);
  EXPECT_EQ(orient2d({-huge, 0}, {huge, 1}, {huge, -1}), -1);
  EXPECT_EQ(orient2d({-huge, -huge}, {huge, huge}, {0, 0}), 0);
  EXPECT_EQ(orient2d({-huge, -huge}, {huge, huge}, {0, tiny}), 1);
  EXPECT_EQ(orient2d({-huge, -huge}, {huge, huge}, {tiny, 0}), -1);
  EXPECT_EQ(orient2d({huge, tiny}, {-huge, tiny}, {0, 0}), 1);  // below a leftward line
}

TEST(Orient2d, IsConsistentUnderPermutation) {
  // An exact predicate is antisymmetric and cyclic on any input, degenerate or not.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::uniform_int_distribution<int> ulps(-4, 4);
  for (int trial = 0; trial < 100000; ++trial) {
    const Vector2d a(unit(rng), unit(rng)), b(unit(rng), unit(rng));
    Vector2d c = a + unit(rng) * (b - a);
    for (int k = 0; k < 2; ++k) {
      for (int u = ulps(rng); u != 0; u += u > 0 ? -1 : 1)
        c[k] = std::nextafter(c[k], u > 0 ? 2.0 : -2.0);
    }
    const int s = orient2d(a, b, c);
    ASSERT_EQ(orient2d(b, c, a), s);
    ASSERT_EQ(orient2d(c, a, b), s);
    ASSERT_EQ(orient2d(b, a, c), -s);
    ASSERT_EQ(orient2d(a, c, b), -s);
  }
}

// --- convexHull -------------------------------------------------------------------------------

// Checks the hull promises: indices valid and distinct in position, counter-clockwise and
// strictly convex (no collinear vertex), starting at the lowest-then-leftmost point, every input
// point on or inside it (so, its vertices being input points, it is the hull).
void expectHull(const std::vector<Vector2d>& points, const std::vector<uint32_t>& hull) {
  std::set<std::pair<double, double>> distinct;
  for (const Vector2d& p : points) distinct.insert({p.y(), p.x()});
  std::set<std::pair<double, double>> seen;
  for (uint32_t i : hull) {
    ASSERT_LT(i, points.size());
    EXPECT_TRUE(seen.insert({points[i].y(), points[i].x()}).second) << "repeated vertex";
  }
  if (points.empty()) {
    EXPECT_TRUE(hull.empty());
    return;
  }
  ASSERT_FALSE(hull.empty());
  const auto lowest = *distinct.begin();
  EXPECT_EQ(points[hull[0]].y(), lowest.first);
  EXPECT_EQ(points[hull[0]].x(), lowest.second);
  if (distinct.size() == 1) {
    EXPECT_EQ(hull.size(), 1u);
    return;
  }
  const std::size_t n = hull.size();
  if (n == 2) {
    // All collinear: both ends, every point between them.
    for (const Vector2d& p : points) {
      EXPECT_EQ(orient2d(points[hull[0]], points[hull[1]], p), 0);
      EXPECT_GE((p - points[hull[0]]).dot(points[hull[1]] - points[hull[0]]), 0);
      EXPECT_GE((p - points[hull[1]]).dot(points[hull[0]] - points[hull[1]]), 0);
    }
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Vector2d& a = points[hull[i]];
    const Vector2d& b = points[hull[(i + 1) % n]];
    EXPECT_EQ(orient2d(a, b, points[hull[(i + 2) % n]]), 1) << "not strictly convex at " << i;
    for (const Vector2d& p : points) ASSERT_GE(orient2d(a, b, p), 0) << "point outside edge " << i;
  }
}

// Hull edges by brute force: directed (p, q) is one iff every point is strictly left of it or on
// the closed segment pq. Returned as position pairs, to compare with any index choice.
std::set<std::pair<std::pair<double, double>, std::pair<double, double>>> bruteForceEdges(
    const std::vector<Vector2d>& points) {
  std::set<std::pair<std::pair<double, double>, std::pair<double, double>>> edges;
  for (const Vector2d& p : points) {
    for (const Vector2d& q : points) {
      if (p == q) continue;
      bool edge = true;
      for (const Vector2d& r : points) {
        const int o = orient2d(p, q, r);
        if (o < 0 || (o == 0 && ((r - p).dot(q - p) < 0 || (r - q).dot(p - q) < 0))) {
          edge = false;
          break;
        }
      }
      if (edge) edges.insert({{p.x(), p.y()}, {q.x(), q.y()}});
    }
  }
  return edges;
}

auto hullEdges(const std::vector<Vector2d>& points, const std::vector<uint32_t>& hull) {
  std::set<std::pair<std::pair<double, double>, std::pair<double, double>>> edges;
  for (std::size_t i = 0; hull.size() >= 3 && i < hull.size(); ++i) {
    const Vector2d& p = points[hull[i]];
    const Vector2d& q = points[hull[(i + 1) % hull.size()]];
    edges.insert({{p.x(), p.y()}, {q.x(), q.y()}});
  }
  return edges;
}

TEST(ConvexHull, SmallInputs) {
  EXPECT_TRUE(convexHull({}).empty());
  EXPECT_EQ(convexHull({{3, 4}}), (std::vector<uint32_t>{0}));
  EXPECT_EQ(convexHull({{3, 4}, {3, 4}}), (std::vector<uint32_t>{0}));
  EXPECT_EQ(convexHull({{3, 4}, {1, 2}}), (std::vector<uint32_t>{1, 0}));
  EXPECT_EQ(convexHull({{0, 0}, {2, 2}, {1, 1}}), (std::vector<uint32_t>{0, 1}));
  EXPECT_EQ(convexHull({{0, 1}, {1, 0}, {2, 1}}), (std::vector<uint32_t>{1, 2, 0}));
  EXPECT_EQ(convexHull({{0, 1}, {2, 1}, {1, 0}}), (std::vector<uint32_t>{2, 1, 0}));
  // Lowest, then leftmost of the lowest.
  EXPECT_EQ(convexHull({{1, 1}, {1, 0}, {0, 0}, {0, 1}}), (std::vector<uint32_t>{2, 1, 0, 3}));
}

TEST(ConvexHull, RandomPointsMatchBruteForce) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 3 + trial % 60;
    std::vector<Vector2d> points;
    if (trial % 3 == 0) {
      std::uniform_real_distribution<double> unit(-1, 1);
      for (int i = 0; i < n; ++i) points.emplace_back(unit(rng), unit(rng));
    } else if (trial % 3 == 1) {
      // Near a circle: most points are on the hull.
      std::uniform_real_distribution<double> angle(0, 6.283185307179586);
      std::uniform_real_distribution<double> radius(0.999, 1);
      for (int i = 0; i < n; ++i) {
        const double t = angle(rng), r = radius(rng);
        points.emplace_back(r * std::cos(t), r * std::sin(t));
      }
    } else {
      // Small integers: plenty of duplicates and collinear triples.
      std::uniform_int_distribution<int> small(-3, 3);
      for (int i = 0; i < n; ++i) points.emplace_back(small(rng), small(rng));
    }
    SCOPED_TRACE(trial);
    const std::vector<uint32_t> hull = convexHull(points);
    expectHull(points, hull);
    if (hull.size() >= 3) {
      EXPECT_EQ(hullEdges(points, hull), bruteForceEdges(points));
    }
  }
  // And one large set, checked by the edge test alone.
  std::uniform_real_distribution<double> unit(-100, 100);
  std::vector<Vector2d> many;
  for (int i = 0; i < 20000; ++i) many.emplace_back(unit(rng), unit(rng));
  expectHull(many, convexHull(many));
}

TEST(ConvexHull, CollinearPointsGiveTheTwoEnds) {
  std::mt19937 rng(6);
  std::vector<Vector2d> sloped, vertical, horizontal;
  for (int x = -10; x <= 10; ++x) {
    sloped.emplace_back(x, 2 * x + 1);
    vertical.emplace_back(3, x);
    horizontal.emplace_back(x, -4);
  }
  for (auto* points : {&sloped, &vertical, &horizontal}) {
    std::shuffle(points->begin(), points->end(), rng);
    points->push_back(points->front());  // a duplicate too
    const std::vector<uint32_t> hull = convexHull(*points);
    ASSERT_EQ(hull.size(), 2u);
    expectHull(*points, hull);
  }
  const std::vector<uint32_t> h = convexHull(horizontal);
  EXPECT_EQ(horizontal[h[0]], Vector2d(-10, -4));
  EXPECT_EQ(horizontal[h[1]], Vector2d(10, -4));
  const std::vector<uint32_t> v = convexHull(vertical);
  EXPECT_EQ(vertical[v[0]], Vector2d(3, -10));
  EXPECT_EQ(vertical[v[1]], Vector2d(3, 10));
}

TEST(ConvexHull, DuplicatesAreDropped) {
  std::vector<Vector2d> points;
  for (int copy = 0; copy < 5; ++copy) {
    for (const Vector2d& p : {Vector2d(0, 0), Vector2d(4, 0), Vector2d(4, 3), Vector2d(0, 3),
                              Vector2d(2, 1), Vector2d(-0.0, 0)})
      points.push_back(p);
  }
  const std::vector<uint32_t> hull = convexHull(points);
  ASSERT_EQ(hull.size(), 4u);
  expectHull(points, hull);
  EXPECT_EQ(hull, (std::vector<uint32_t>{0, 1, 2, 3}));  // the first of equal points
}

TEST(ConvexHull, IntegerGridsKeepOnlyTheirCorners) {
  std::mt19937 rng(7);
  std::vector<Vector2d> square, triangle;
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j) {
      square.emplace_back(i, j);
      if (i + j < 20) triangle.emplace_back(3 * i + j, 2 * j - i);  // a sheared lattice
    }
  }
  std::shuffle(square.begin(), square.end(), rng);
  std::shuffle(triangle.begin(), triangle.end(), rng);
  const std::vector<uint32_t> s = convexHull(square);
  ASSERT_EQ(s.size(), 4u);
  expectHull(square, s);
  const std::vector<Vector2d> corners = {{0, 0}, {19, 0}, {19, 19}, {0, 19}};
  for (int k = 0; k < 4; ++k) EXPECT_EQ(square[s[k]], corners[k]);
  const std::vector<uint32_t> t = convexHull(triangle);
  ASSERT_EQ(t.size(), 3u);
  expectHull(triangle, t);
  EXPECT_EQ(hullEdges(triangle, t), bruteForceEdges(triangle));
  // Points along the edges of a square, and its centre: only the corners remain.
  std::vector<Vector2d> rim;
  for (int k = 0; k <= 8; ++k) {
    rim.emplace_back(k, 0);
    rim.emplace_back(8, k);
    rim.emplace_back(8 - k, 8);
    rim.emplace_back(0, 8 - k);
  }
  rim.emplace_back(4, 4);
  EXPECT_EQ(convexHull(rim).size(), 4u);
  expectHull(rim, convexHull(rim));
}

TEST(ConvexHull, NearlyCollinearPointsGiveAnExactHull) {
  // Kettner et al.'s configuration: a 2^-53 grid around (0.5, 0.5) with (12, 12) and (24, 24).
  // Every coordinate is a multiple of 2^-53 below 2^5, so scaled by 2^53 they are integers below
  // 2^58 and an __int128 determinant is exact: an independent check of the hull.
  std::vector<Vector2d> points = {{12, 12}, {24, 24}};
  for (int i = 0; i < 24; ++i) {
    for (int j = 0; j < 24; ++j) points.emplace_back(0.5 + i * 0x1p-53, 0.5 + j * 0x1p-53);
  }
  std::mt19937 rng(8);
  std::shuffle(points.begin(), points.end(), rng);
  auto integer = [](double x) { return static_cast<int64_t>(std::ldexp(x, 53)); };
  auto exact = [&](const Vector2d& a, const Vector2d& b, const Vector2d& c) {
    return exactOrient(integer(a.x()), integer(a.y()), integer(b.x()), integer(b.y()),
                       integer(c.x()), integer(c.y()));
  };
  const std::vector<uint32_t> hull = convexHull(points);
  ASSERT_GE(hull.size(), 3u);
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Vector2d& a = points[hull[i]];
    const Vector2d& b = points[hull[(i + 1) % hull.size()]];
    EXPECT_EQ(exact(a, b, points[hull[(i + 2) % hull.size()]]), 1) << i;
    for (const Vector2d& p : points) ASSERT_GE(exact(a, b, p), 0) << i;
  }
  // In grid steps the hull is the corners (0, 0), (23, 0), (0, 23) and the far point (24, 24);
  // (12, 12) and the corner (23, 23) lie on y = x, inside, just off the edges to (24, 24).
  EXPECT_EQ(hull.size(), 4u);
  EXPECT_EQ(points[hull[0]], Vector2d(0.5, 0.5));
  EXPECT_EQ(points[hull[1]], Vector2d(0.5 + 23 * 0x1p-53, 0.5));
  EXPECT_EQ(points[hull[2]], Vector2d(24, 24));
  EXPECT_EQ(points[hull[3]], Vector2d(0.5, 0.5 + 23 * 0x1p-53));
}

}  // namespace
}  // namespace bodyfit
