// Seeded random streams for the plant. Every draw of a run descends from the scenario seed, each
// subsystem with its own stream, so adding draws in one place never shifts another's sequence.
// The conversions are written out (not std::*_distribution, whose algorithms differ between
// standard libraries) so that a seed means the same numbers everywhere.
#pragma once

#include <cmath>
#include <cstdint>

namespace spheres::plant {

/// A 64-bit seed for stream `stream` of run seed `seed` (SplitMix64), for components that own
/// their generator.
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  auto mix = [](std::uint64_t x) {
    x += 0x9E3779B97F4A7C15ULL;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
    return x ^ (x >> 31);
  };
  return mix(seed * 0x9E3779B97F4A7C15ULL + mix(stream));
}

class RandomStream {
 public:
  RandomStream() = default;
  /// Stream `stream` of run seed `seed` (SplitMix64 of both, so nearby seeds are unrelated).
  RandomStream(std::uint64_t seed, std::uint64_t stream) {
    std::uint64_t x = derive_seed(seed, stream);
    for (auto& w : s_) w = x = derive_seed(x, 0x5EED);  // never all zero
  }

  /// xoshiro256** (Blackman & Vigna): small state, fast, and the same on every platform.
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  ///< [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  bool bernoulli(double p) { return uniform() < p; }
  /// Standard normal by Marsaglia's polar method (both values used; no trigonometry).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }
  double normal(double sigma) { return sigma * normal(); }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4] = {1, 2, 3, 4};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace spheres::plant
