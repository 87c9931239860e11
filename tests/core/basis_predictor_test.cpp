#include "model/basis_predictor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "bodyfit/vertex_codec.h"

namespace bodyfit::packing {
namespace {

// An n × n grid of vertices, two triangles per cell (counter-clockwise), index y · n + x.
std::vector<uint32_t> gridFaces(uint32_t n) {
  std::vector<uint32_t> faces;
  for (uint32_t y = 0; y + 1 < n; ++y)
    for (uint32_t x = 0; x + 1 < n; ++x) {
      const uint32_t a = y * n + x, b = a + 1, c = a + n, d = c + 1;
      faces.insert(faces.end(), {a, b, d, a, d, c});
    }
  return faces;
}

std::vector<uint32_t> identityOrder(uint32_t v) {
  std::vector<uint32_t> order(v);
  std::iota(order.begin(), order.end(), 0u);
  return order;
}

std::vector<uint32_t> shuffledOrder(uint32_t v, std::mt19937& rng) {
  std::vector<uint32_t> order = identityOrder(v);
  std::shuffle(order.begin(), order.end(), rng);
  return order;
}

std::vector<int16_t> randomValues(std::size_t count, std::mt19937& rng) {
  std::uniform_int_distribution<int> value(-32768, 32767);
  std::vector<int16_t> values(count);
  for (int16_t& x : values) x = static_cast<int16_t>(value(rng));
  return values;
}

// A smooth field, `perVertex` values per grid vertex: waves of a few hundred levels across the
// grid, like a principal direction's, plus ±1 of noise.
std::vector<int16_t> smoothField(uint32_t n, std::size_t perVertex,
                                 const std::vector<uint32_t>& order) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> noise(-1, 1);
  std::vector<int16_t> values;
  for (uint32_t vertex : order) {
    const double x = static_cast<double>(vertex % n) / n, y = static_cast<double>(vertex / n) / n;
    for (std::size_t j = 0; j < perVertex; ++j) {
      const double phase = 0.7 * static_cast<double>(j), k = 1 + 0.5 * static_cast<double>(j);
      const double f = 800 * std::sin(3.1 * k * x + phase) * std::cos(2.3 * y + phase);
      values.push_back(static_cast<int16_t>(std::lround(f) + noise(rng)));
    }
  }
  return values;
}

void expectRoundTrip(const BasisPredictor& p, const std::vector<int16_t>& original,
                     std::size_t perVertex) {
  std::vector<int16_t> values = original;
  ASSERT_TRUE(toStoredForm(p, values, perVertex));
  ASSERT_TRUE(fromStoredForm(p, values, perVertex));
  EXPECT_EQ(values, original);
}

TEST(BasisPredictor, RoundTripIsExactOnRandomValuesAndExtremes) {
  std::mt19937 rng(7);
  const uint32_t n = 12;
  const std::vector<uint32_t> faces = gridFaces(n);
  for (const std::vector<uint32_t>& order : {identityOrder(n * n), shuffledOrder(n * n, rng)}) {
    const BasisPredictor p = makeBasisPredictor(faces, order);
    for (std::size_t perVertex : {1u, 6u, 7u}) {
      const std::size_t count = n * n * perVertex;
      expectRoundTrip(p, randomValues(count, rng), perVertex);
      expectRoundTrip(p, std::vector<int16_t>(count, -32768), perVertex);
      expectRoundTrip(p, std::vector<int16_t>(count, 32767), perVertex);
      std::vector<int16_t> alternating(count);
      for (std::size_t i = 0; i < count; ++i)
        alternating[i] = (i * 7919 % 3 == 0) ? int16_t{-32768} : int16_t{32767};
      expectRoundTrip(p, alternating, perVertex);
    }
  }
}

TEST(BasisPredictor, SmoothFieldRoundTripsAndEncodesSmaller) {
  if (!codec::canEncodeVertexBuffer()) GTEST_SKIP() << "no vertex encoder in this build";
  const uint32_t n = 64;
  const std::size_t perVertex = 6;  // a 12-byte codec vertex, as a two-component basis chunk
  const std::vector<uint32_t> order = identityOrder(n * n);
  const BasisPredictor p = makeBasisPredictor(gridFaces(n), order);
  const std::vector<int16_t> raw = smoothField(n, perVertex, order);
  expectRoundTrip(p, raw, perVertex);
  std::vector<int16_t> stored = raw;
  ASSERT_TRUE(toStoredForm(p, stored, perVertex));
  auto encodedBytes = [&](const std::vector<int16_t>& values) {
    return codec::encodeVertexBuffer(reinterpret_cast<const uint8_t*>(values.data()), n * n,
                                     perVertex * sizeof(int16_t))
        .size();
  };
  const std::size_t storedBytes = encodedBytes(stored), rawBytes = encodedBytes(raw);
  EXPECT_LT(storedBytes, rawBytes * 9 / 10) << storedBytes << " against " << rawBytes;
}

TEST(BasisPredictor, AnyStoredValuesInvertAndTheMapIsABijection) {
  // fromStoredForm accepts every input; toStoredForm undoes it, so no two stored forms decode to
  // the same values.
  std::mt19937 rng(11);
  const uint32_t n = 9;
  const BasisPredictor p = makeBasisPredictor(gridFaces(n), shuffledOrder(n * n, rng));
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<int16_t> hostile = randomValues(n * n * 6, rng);
    std::vector<int16_t> values = hostile;
    ASSERT_TRUE(fromStoredForm(p, values, 6));
    ASSERT_TRUE(toStoredForm(p, values, 6));
    EXPECT_EQ(values, hostile);
  }
}

TEST(BasisPredictor, HostileMeshesAreSafeAndStillRoundTrip) {
  std::mt19937 rng(13);
  const uint32_t v = 50;
  std::uniform_int_distribution<uint32_t> index(0, v + 5);  // some indices out of range
  std::vector<uint32_t> faces;
  for (int t = 0; t < 400; ++t) faces.push_back(index(rng));
  faces.insert(faces.end(), {0, 0, 0, 1, 1, 2, 0xFFFFFFFFu, 3, 4});  // degenerate, out of range
  for (uint32_t t = 2; t < v; ++t)
    faces.insert(faces.end(), {0, 1, t, 0, 1, t});  // fan on one edge
  faces.push_back(7);                               // a trailing partial triangle
  std::vector<uint32_t> order = shuffledOrder(v, rng);
  order[3] = order[4];           // a repeated entry
  order.push_back(0xFFFFFFF0u);  // an entry out of range
  const BasisPredictor p = makeBasisPredictor(faces, order);
  EXPECT_EQ(p.vertexCount, order.size());
  for (std::size_t i = 0; i < p.vertexCount; ++i) {
    EXPECT_LE(p.neighbourStart[i + 1] - p.neighbourStart[i], 64u);
    for (std::size_t e = p.neighbourStart[i]; e < p.neighbourStart[i + 1]; ++e)
      EXPECT_LT(p.neighbours[e], i);
    for (std::size_t e = p.parallelogramStart[i]; e < p.parallelogramStart[i + 1]; ++e)
      EXPECT_LT(p.parallelograms[e], i);
  }
  expectRoundTrip(p, randomValues(order.size() * 3, rng), 3);
  std::vector<int16_t> hostile = randomValues(order.size() * 3, rng);
  EXPECT_TRUE(fromStoredForm(p, hostile, 3));
}

TEST(BasisPredictor, WrongSizesAreRefusedAndLeaveValuesUnchanged) {
  const BasisPredictor p = makeBasisPredictor(gridFaces(4), identityOrder(16));
  std::vector<int16_t> values(16 * 6 - 1, 5);
  const std::vector<int16_t> before = values;
  EXPECT_FALSE(toStoredForm(p, values, 6));
  EXPECT_FALSE(fromStoredForm(p, values, 6));
  EXPECT_FALSE(toStoredForm(p, values, 0));
  EXPECT_EQ(values, before);
  const BasisPredictor empty = makeBasisPredictor({}, {});
  std::vector<int16_t> none;
  EXPECT_TRUE(toStoredForm(empty, none, 6));
  EXPECT_TRUE(fromStoredForm(empty, none, 6));
}

}  // namespace
}  // namespace bodyfit::packing
