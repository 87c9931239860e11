// Andrew's monotone chain convex hull (A. M. Andrew, "Another efficient algorithm for convex hulls
// in two dimensions", IPL 9(5), 1979) on an exact orientation predicate in the manner of
// J. R. Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust Geometric
// Predicates" (DCG 18(3), 1997): a floating-point filter, then an exact sum of error-free
// products, then, for inputs whose products would overflow or underflow, an exact fixed-point sum.
//
// Why exact rather than toleranced (docs/method.md §3): the first Graham scan of this project had a
// faulty to-left test, and a hull on an inconsistent test can be non-convex or lose extreme points.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "geometry/plane_cut.h"

// Contracting a·b − c into a fused multiply-add would change the rounding that Dekker's product
// below relies on. Clang contracts by default (GCC only in its GNU modes, where twoProduct uses an
// explicit fma whenever the hardware has one).
#if defined(__clang__)
#pragma clang fp contract(off)
#endif

namespace bodyfit::geometry {
namespace {

constexpr double kEpsilon = 0x1p-53;  // half an ulp of 1: the unit roundoff of round-to-nearest

// Shewchuk's bound for det = (ax−cx)(by−cy) − (ay−cy)(bx−cx) evaluated in doubles: if
// |det| > kFilterBound·(|left| + |right|), det has the sign of the exact value. The bound assumes
// no underflow; kUnderflowSlack covers the absolute error of a gradual underflow (< 2^-1074 per
// operation) so the filter can still be trusted on tiny inputs.
constexpr double kFilterBound = (3.0 + 16.0 * kEpsilon) * kEpsilon;
constexpr double kUnderflowSlack = 0x1p-1000;

// --- Error-free transformations (Knuth's TwoSum; Dekker's TwoProduct with Veltkamp's split).
// Exact while nothing overflows or underflows; the caller checks the exponent range first.

inline void twoSum(double a, double b, double& sum, double& error) {
  sum = a + b;
  const double bVirtual = sum - a;
  const double aVirtual = sum - bVirtual;
  error = (a - aVirtual) + (b - bVirtual);
}

inline void split(double a, double& high, double& low) {
  constexpr double kSplitter = 0x1p27 + 1.0;  // 2^⌈53/2⌉ + 1
  const double c = kSplitter * a;
  high = c - (c - a);
  low = a - high;
}

// a·b = product + error exactly. With hardware fused multiply-add (GCC says so by __FP_FAST_FMA)
// the error is one fma; otherwise Dekker's split, as on the wasm target, which has no fma and
// where a software one would be far slower. (Without an fma instruction nothing can be
// contracted, and clang's contraction is off above, so the split stays exact.)
inline void twoProduct(double a, double b, double& product, double& error) {
  product = a * b;
#if defined(__FP_FAST_FMA)
  error = std::fma(a, b, -product);
#else
  double aHigh, aLow, bHigh, bLow;
  split(a, aHigh, aLow);
  split(b, bHigh, bLow);
  error = aLow * bLow - (((product - aHigh * bHigh) - aLow * bHigh) - aHigh * bLow);
#endif
}

// Adds b to the expansion e[0..n) (nonoverlapping, increasing magnitude, no zeros) in place and
// returns its new length: Shewchuk's Grow-Expansion with zero elimination, which keeps those
// properties, so the sign of the sum is the sign of the last component.
int growExpansion(double* e, int n, double b) {
  double q = b;
  int m = 0;
  for (int i = 0; i < n; ++i) {
    double sum, error;
    twoSum(q, e[i], sum, error);
    q = sum;
    if (error != 0) e[m++] = error;
  }
  if (q != 0 || m == 0) e[m++] = q;
  return m;
}

int sign(double x) { return (x > 0) - (x < 0); }

// The six products of the expanded determinant, with the sign each enters with:
// det = ax·by − ay·bx + bx·cy − by·cx + cx·ay − cy·ax.
struct Products {
  double x[6], y[6];
  Products(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c)
      : x{a.x(), -a.y(), b.x(), -b.y(), c.x(), -c.y()}, y{b.y(), b.x(), c.y(),
                                                          c.x(), a.y(), a.x()} {}
};

// Every product and its rounding error are representable when each non-zero coordinate lies in
// [2^-480, 2^480]: products stay within [2^-960, 2^962], far from overflow, and their error terms,
// multiples of ulp(x)·ulp(y) >= 2^-1064, are not below the smallest subnormal.
bool expansionIsExact(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                      const Eigen::Vector2d& c) {
  for (double x : {a.x(), a.y(), b.x(), b.y(), c.x(), c.y()}) {
    const double m = std::fabs(x);
    if (m != 0 && (m < 0x1p-480 || m > 0x1p480)) return false;
  }
  return true;
}

// Sign of the exact determinant as a sum of twelve error-free product components.
int orientExpansion(const Products& p) {
  std::array<double, 13> e{};
  int n = 0;
  for (int k = 0; k < 6; ++k) {
    double product, error;
    twoProduct(p.x[k], p.y[k], product, error);
    n = growExpansion(e.data(), n, error);
    n = growExpansion(e.data(), n, product);
  }
  return sign(e[n - 1]);
}

// For the rest (exponents near the ends of the double range) every double is m·2^e with an
// integer |m| < 2^53 and e >= −1126, so each product is an integer < 2^106 times 2^(e1 + e2) with
// e1 + e2 >= −2252: summed in base-2^32 fixed point from 2^−2252 up, all six are exact. Slow but
// only reached by inputs no mesh in millimetres produces.
class FixedPoint {
 public:
  static constexpr int kBias = 2252;
  static constexpr int kWords = 136;  // 4352 bits: 2^(1942 + 106) · 6 · 2^2252 fits

  void add(double x, double y) {
    int ex, ey;
    const double fx = std::frexp(std::fabs(x), &ex), fy = std::frexp(std::fabs(y), &ey);
    const auto mx = static_cast<uint64_t>(std::ldexp(fx, 53));
    const auto my = static_cast<uint64_t>(std::ldexp(fy, 53));
    const int shift = ex - 53 + ey - 53 + kBias;
    // Schoolbook on 32-bit halves: four partial products, each < 2^64.
    const uint64_t xs[2] = {mx & 0xffffffffu, mx >> 32}, ys[2] = {my & 0xffffffffu, my >> 32};
    for (int i = 0; i < 2; ++i) {
      for (int j = 0; j < 2; ++j) {
        const uint64_t part = xs[i] * ys[j];
        addWord(part & 0xffffffffu, shift + 32 * (i + j));
        addWord(part >> 32, shift + 32 * (i + j + 1));
      }
    }
  }

  // Propagates carries so every word is a base-2^32 digit.
  void normalize() {
    uint64_t carry = 0;
    for (uint64_t& w : words_) {
      const uint64_t t = w + carry;
      w = t & 0xffffffffu;
      carry = t >> 32;
    }
  }

  // −1, 0, +1 as this (normalized) is less than, equal to, greater than other (normalized).
  int compare(const FixedPoint& other) const {
    for (int i = kWords - 1; i >= 0; --i) {
      if (words_[i] != other.words_[i]) return words_[i] > other.words_[i] ? 1 : -1;
    }
    return 0;
  }

 private:
  // Adds a value < 2^32 at bit `offset`. Words hold un-carried sums: a few dozen additions of
  // < 2^32 reach one word, far below 2^64.
  void addWord(uint64_t value, int offset) {
    const uint64_t shifted = value << (offset % 32);  // < 2^63
    words_[offset / 32] += shifted & 0xffffffffu;
    words_[offset / 32 + 1] += shifted >> 32;
  }

  std::array<uint64_t, kWords> words_{};
};

int orientFixedPoint(const Products& p) {
  FixedPoint positive, negative;
  for (int k = 0; k < 6; ++k) {
    if (p.x[k] == 0 || p.y[k] == 0) continue;
    ((p.x[k] < 0) != (p.y[k] < 0) ? negative : positive).add(p.x[k], p.y[k]);
  }
  positive.normalize();
  negative.normalize();
  return positive.compare(negative);
}

}  // namespace

int orient2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const double left = (a.x() - c.x()) * (b.y() - c.y());
  const double right = (a.y() - c.y()) * (b.x() - c.x());
  const double det = left - right;
  // Any overflow makes the bound infinite or NaN, and the comparison false.
  const double bound = kFilterBound * (std::fabs(left) + std::fabs(right)) + kUnderflowSlack;
  if (std::fabs(det) > bound) return sign(det);
  const Products products(a, b, c);
  if (expansionIsExact(a, b, c)) return orientExpansion(products);
  // Infinities and NaN are outside the contract; 0 rather than undefined integer conversions.
  if (!a.allFinite() || !b.allFinite() || !c.allFinite()) return 0;
  return orientFixedPoint(products);
}

std::vector<uint32_t> convexHull(const std::vector<Eigen::Vector2d>& points) {
  std::vector<uint32_t> order(points.size());
  std::iota(order.begin(), order.end(), 0u);
  // Sweeping in (y, x) order makes the first chain the right side from the lowest-then-leftmost
  // point up, so the hull comes out counter-clockwise and starting there, as promised.
  auto below = [&](uint32_t i, uint32_t j) {
    const Eigen::Vector2d &p = points[i], &q = points[j];
    return p.y() < q.y() || (p.y() == q.y() && (p.x() < q.x() || (p.x() == q.x() && i < j)));
  };
  std::sort(order.begin(), order.end(), below);
  order.erase(std::unique(order.begin(), order.end(),
                          [&](uint32_t i, uint32_t j) { return points[i] == points[j]; }),
              order.end());
  if (order.size() < 3) return order;

  // Popping on orient <= 0 (not < 0) drops collinear points, including all-collinear input.
  std::vector<uint32_t> hull;
  hull.reserve(order.size() + 1);
  auto turnsLeft = [&](uint32_t next) {
    const std::size_t n = hull.size();
    return orient2d(points[hull[n - 2]], points[hull[n - 1]], points[next]) > 0;
  };
  for (uint32_t i : order) {
    while (hull.size() >= 2 && !turnsLeft(i)) hull.pop_back();
    hull.push_back(i);
  }
  const std::size_t rightSide = hull.size() + 1;
  for (auto it = order.rbegin() + 1; it != order.rend(); ++it) {
    while (hull.size() >= rightSide && !turnsLeft(*it)) hull.pop_back();
    hull.push_back(*it);
  }
  hull.pop_back();  // the start point again
  return hull;
}

}  // namespace bodyfit::geometry
