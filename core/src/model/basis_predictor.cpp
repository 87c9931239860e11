#include "model/basis_predictor.h"

#include <algorithm>
#include <array>
#include <limits>
#include <utility>

namespace bodyfit::packing {
namespace {

constexpr uint32_t kUnlisted = std::numeric_limits<uint32_t>::max();
// At most this many earlier neighbours and parallelograms per vertex (the earliest listed): far
// more than any real mesh has, and it bounds a hostile mesh's per-vertex work and the prediction's
// integer range.
constexpr std::size_t kMaxTerms = 64;

// Floor division for a positive divisor (C++ division truncates towards zero).
int64_t floorDiv(int64_t a, int64_t n) { return a >= 0 ? a / n : -((-a + n - 1) / n); }
// sum / n rounded to nearest, halves up.
int64_t roundedMean(int64_t sum, int64_t n) { return floorDiv(2 * sum + n, 2 * n); }

// Modular conversions (well defined for every value, unlike a narrowing cast to a signed type
// before C++20).
int16_t toInt16(uint16_t u) {
  return u < 0x8000 ? static_cast<int16_t>(u)
                    : static_cast<int16_t>(static_cast<int32_t>(u) - 0x10000);
}
int8_t toInt8(uint8_t u) {
  return u < 0x80 ? static_cast<int8_t>(u) : static_cast<int8_t>(static_cast<int32_t>(u) - 0x100);
}
uint16_t wrap16(int64_t x) { return static_cast<uint16_t>(static_cast<uint64_t>(x)); }

// CSR from (owner, item) pairs over `count` owners (pairs sorted by owner).
void toCsr(const std::vector<std::pair<uint32_t, uint32_t>>& pairs, std::size_t count,
           std::vector<std::size_t>& start) {
  start.assign(count + 1, 0);
  for (const auto& p : pairs) ++start[p.first + 1];
  for (std::size_t i = 0; i < count; ++i) start[i + 1] += start[i];
}

// The predictions of the `perVertex` values of the vertex at position i, from positions before i
// only, into pred[0 .. perVertex).
void predict(const BasisPredictor& p, const std::vector<int16_t>& values, std::size_t perVertex,
             std::size_t i, std::vector<int64_t>& pred, std::vector<int64_t>& sum) {
  const int16_t* base = values.data();
  const std::size_t n0 = p.neighbourStart[i], n1 = p.neighbourStart[i + 1];
  if (n0 == n1) {
    for (std::size_t j = 0; j < perVertex; ++j)
      pred[j] = i == 0 ? 0 : base[(i - 1) * perVertex + j];
    return;
  }
  std::fill(pred.begin(), pred.end(), 0);  // the neighbours' sum
  for (std::size_t e = n0; e < n1; ++e) {
    const int16_t* v = base + std::size_t{p.neighbours[e]} * perVertex;
    for (std::size_t j = 0; j < perVertex; ++j) pred[j] += v[j];
  }
  const auto n = static_cast<int64_t>(n1 - n0);
  const std::size_t q0 = p.parallelogramStart[i], q1 = p.parallelogramStart[i + 1];
  if (q0 == q1) {
    for (std::size_t j = 0; j < perVertex; ++j) pred[j] = roundedMean(pred[j], n);
    return;
  }
  std::fill(sum.begin(), sum.end(), 0);  // the parallelograms' sum
  for (std::size_t e = q0; e < q1; e += 3) {
    const int16_t* b = base + std::size_t{p.parallelograms[e]} * perVertex;
    const int16_t* c = base + std::size_t{p.parallelograms[e + 1]} * perVertex;
    const int16_t* a = base + std::size_t{p.parallelograms[e + 2]} * perVertex;
    for (std::size_t j = 0; j < perVertex; ++j) sum[j] += int64_t{b[j]} + c[j] - a[j];
  }
  // (parallelogram mean + neighbour mean) / 2, rounded once: with at most kMaxTerms of each the
  // products stay far inside int64 (|sums| ≤ kMaxTerms · 3 · 2^15).
  const auto m = static_cast<int64_t>((q1 - q0) / 3);
  for (std::size_t j = 0; j < perVertex; ++j)
    pred[j] = roundedMean(sum[j] * n + pred[j] * m, 2 * n * m);
}

// Of entries sorted by owner, the first kMaxTerms of each owner.
template <typename T>
void keepEarliest(std::vector<std::pair<uint32_t, T>>& entries) {
  std::size_t kept = 0, run = 0;
  for (std::size_t e = 0; e < entries.size(); ++e) {
    run = (e > 0 && entries[e].first == entries[e - 1].first) ? run + 1 : 0;
    if (run < kMaxTerms) entries[kept++] = entries[e];
  }
  entries.resize(kept);
}

bool fits(const BasisPredictor& p, const std::vector<int16_t>& values, std::size_t perVertex) {
  return perVertex > 0 && p.neighbourStart.size() == p.vertexCount + 1 &&
         p.parallelogramStart.size() == p.vertexCount + 1 &&
         values.size() / perVertex == p.vertexCount && values.size() % perVertex == 0;
}

}  // namespace

BasisPredictor makeBasisPredictor(const std::vector<uint32_t>& faces,
                                  const std::vector<uint32_t>& order) {
  BasisPredictor p;
  p.vertexCount = order.size();
  // position[template index]: where the order lists it (its first listing), or kUnlisted.
  // Template indices are below V = order.size() (the order is a permutation of them); others
  // count as unlisted, so no input makes this allocate more than the order's size.
  std::vector<uint32_t> position(order.size(), kUnlisted);
  auto positionOf = [&](uint32_t index) {
    return index < position.size() ? position[index] : kUnlisted;
  };
  for (std::size_t i = 0; i < order.size() && i < kUnlisted; ++i)
    if (order[i] < position.size() && position[order[i]] == kUnlisted)
      position[order[i]] = static_cast<uint32_t>(i);

  // Triangles as sorted position triples, each once, without repeated or unlisted vertices.
  std::vector<std::array<uint32_t, 3>> triangles;
  triangles.reserve(faces.size() / 3);
  for (std::size_t t = 0; t + 2 < faces.size(); t += 3) {
    std::array<uint32_t, 3> tri{positionOf(faces[t]), positionOf(faces[t + 1]),
                                positionOf(faces[t + 2])};
    std::sort(tri.begin(), tri.end());
    if (tri[2] == kUnlisted || tri[0] == tri[1] || tri[1] == tri[2]) continue;
    triangles.push_back(tri);
  }
  std::sort(triangles.begin(), triangles.end());
  triangles.erase(std::unique(triangles.begin(), triangles.end()), triangles.end());

  // Earlier neighbours: in a sorted triple, each vertex's earlier ones are those before it.
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  pairs.reserve(triangles.size() * 3);
  for (const auto& tri : triangles) {
    pairs.push_back({tri[1], tri[0]});
    pairs.push_back({tri[2], tri[0]});
    pairs.push_back({tri[2], tri[1]});
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  keepEarliest(pairs);
  toCsr(pairs, p.vertexCount, p.neighbourStart);
  p.neighbours.reserve(pairs.size());
  for (const auto& pr : pairs) p.neighbours.push_back(pr.second);

  // Edges (b < c) with the vertex opposite them, sorted so each edge's earliest opposite vertex
  // comes first. Triangles are unique, so an edge lists each opposite vertex once.
  std::vector<std::array<uint32_t, 3>> edges;  // b, c, opposite
  edges.reserve(triangles.size() * 3);
  for (const auto& tri : triangles) {
    edges.push_back({tri[0], tri[1], tri[2]});
    edges.push_back({tri[0], tri[2], tri[1]});
    edges.push_back({tri[1], tri[2], tri[0]});
  }
  std::sort(edges.begin(), edges.end());
  // The corner at tri[2] (the latest of its triangle: the only corner whose opposite edge is
  // entirely earlier) predicts through the earliest other vertex across (tri[0], tri[1]), if that
  // one is earlier than the corner too. At most two entries need looking at: the first, and the
  // second when the first is the corner itself.
  std::vector<std::pair<uint32_t, std::array<uint32_t, 3>>> corners;
  corners.reserve(triangles.size());
  for (const auto& tri : triangles) {
    auto it =
        std::lower_bound(edges.begin(), edges.end(), std::array<uint32_t, 3>{tri[0], tri[1], 0});
    for (int look = 0; look < 2 && it != edges.end() && (*it)[0] == tri[0] && (*it)[1] == tri[1];
         ++look, ++it) {
      const uint32_t a = (*it)[2];
      if (a == tri[2]) continue;
      if (a < tri[2]) corners.push_back({tri[2], {tri[0], tri[1], a}});
      break;
    }
  }
  std::sort(corners.begin(), corners.end());
  keepEarliest(corners);
  p.parallelogramStart.assign(p.vertexCount + 1, 0);
  for (const auto& c : corners) p.parallelogramStart[c.first + 1] += 3;
  for (std::size_t i = 0; i < p.vertexCount; ++i)
    p.parallelogramStart[i + 1] += p.parallelogramStart[i];
  p.parallelograms.reserve(corners.size() * 3);
  for (const auto& c : corners)
    p.parallelograms.insert(p.parallelograms.end(), c.second.begin(), c.second.end());
  return p;
}

bool toStoredForm(const BasisPredictor& p, std::vector<int16_t>& values, std::size_t perVertex) {
  if (!fits(p, values, perVertex)) return false;
  // Residuals, last vertex first so that every prediction still reads original values.
  std::vector<int64_t> pred(perVertex), scratch(perVertex);
  for (std::size_t i = p.vertexCount; i-- > 0;) {
    predict(p, values, perVertex, i, pred, scratch);
    for (std::size_t j = 0; j < perVertex; ++j) {
      int16_t& x = values[i * perVertex + j];
      x = toInt16(wrap16(int64_t{x} - pred[j]));
    }
  }
  // Running byte sums of the balanced split r = 256·hi + lo, lo in [−128, 127].
  std::vector<uint8_t> low(perVertex, 0), high(perVertex, 0);
  for (std::size_t i = 0; i < p.vertexCount; ++i)
    for (std::size_t j = 0; j < perVertex; ++j) {
      int16_t& x = values[i * perVertex + j];
      const int32_t r = x;
      const int32_t lo = ((r + 128) & 255) - 128;
      const int32_t hi = (r - lo) / 256;  // exact; in [−128, 128], 128 wraps to −128
      low[j] = static_cast<uint8_t>(low[j] + static_cast<uint8_t>(lo));  // modulo 256
      high[j] = static_cast<uint8_t>(high[j] + static_cast<uint8_t>(hi));
      x = toInt16(static_cast<uint16_t>(low[j] | (high[j] << 8)));
    }
  return true;
}

bool fromStoredForm(const BasisPredictor& p, std::vector<int16_t>& values, std::size_t perVertex) {
  if (!fits(p, values, perVertex)) return false;
  std::vector<uint8_t> low(perVertex, 0), high(perVertex, 0);  // the previous stored bytes
  std::vector<int64_t> pred(perVertex), scratch(perVertex);
  for (std::size_t i = 0; i < p.vertexCount; ++i) {
    predict(p, values, perVertex, i, pred, scratch);
    for (std::size_t j = 0; j < perVertex; ++j) {
      int16_t& x = values[i * perVertex + j];
      const uint16_t stored = static_cast<uint16_t>(x);
      const uint8_t l = static_cast<uint8_t>(stored & 255), h = static_cast<uint8_t>(stored >> 8);
      const int32_t lo = toInt8(static_cast<uint8_t>(l - low[j]));
      const int32_t hi = toInt8(static_cast<uint8_t>(h - high[j]));
      low[j] = l;
      high[j] = h;
      const int64_t residual = int64_t{hi} * 256 + lo;
      x = toInt16(wrap16(residual + pred[j]));
    }
  }
  return true;
}

}  // namespace bodyfit::packing
