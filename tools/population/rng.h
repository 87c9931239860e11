// The population's random numbers: one seed per candidate from (seed, sex, stream, index), and a
// generator that draws the same numbers with every standard library (std::normal_distribution
// is implementation-defined). Private to tools/population.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

namespace bodyfit::population {

// splitmix64 (Steele, Lea & Flood 2014): seeds per candidate from (seed, sex, stream, index).
inline uint64_t splitmix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline uint64_t candidateSeed(uint64_t seed, const std::string& sex, uint64_t stream,
                              uint64_t index) {
  uint64_t h = splitmix(seed);
  for (char c : sex) h = splitmix(h ^ static_cast<unsigned char>(c));
  return splitmix(splitmix(h ^ stream) ^ index);
}

// xoshiro256** (Blackman & Vigna 2018) and Box–Muller: the same numbers with every standard
// library (std::normal_distribution is implementation-defined).
class Rng {
 public:
  explicit Rng(uint64_t seed) {
    for (uint64_t& s : s_) s = seed = splitmix(seed);
  }
  uint64_t next() {
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double normal() {
    const double u = 1.0 - uniform(), v = uniform();  // u ∈ (0, 1]
    return std::sqrt(-2 * std::log(u)) * std::cos(2 * M_PI * v);
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t s_[4];
};

}  // namespace bodyfit::population
