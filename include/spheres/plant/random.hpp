// Seeded random streams for the plant. Every draw of a run descends from the scenario seed, each
// subsystem with its own stream, so adding draws in one place never shifts another's sequence.
// The conversions are written out (not std::*_distribution, whose algorithms differ between
// standard libraries) so that a seed means the same numbers everywhere.
#pragma once

#include <cmath>
#include <cstddef>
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

/// The ziggurat of the standard normal density f(x) = exp(−x²/2) (unnormalised): 256 layers of
/// equal area V. Layer i ≥ 1 is the rectangle [0, x[i]] × [f(x[i]), f(x[i+1])]; layer 0 is
/// [0, R] × [0, f(R)] plus the tail beyond R, drawn as a rectangle of width x[0] = V/f(R).
/// x[1] = R, x[i+1] = f⁻¹(f(x[i]) + V/x[i]), x[256] = 0. R is Marsaglia and Tsang's for 256
/// layers; V follows from it (R f(R) plus the tail's area √(π/2) erfc(R/√2)). Immutable once
/// built, and built once (the first RandomStream), so every stream shares it.
struct ZigguratTable {
  static constexpr std::size_t kLayers = 256;
  static constexpr double kR = 3.6541528853610088;
  double area = 0.0;      ///< V, each layer's
  double x[kLayers + 1];  ///< the layers' right edges, decreasing
  double f[kLayers + 1];  ///< f(x[i])

  static const ZigguratTable& instance() {
    static const ZigguratTable table;
    return table;
  }

 private:
  ZigguratTable() {
    auto pdf = [](double v) { return std::exp(-0.5 * v * v); };
    area = kR * pdf(kR) + std::sqrt(std::acos(-1.0) / 2.0) * std::erfc(kR / std::sqrt(2.0));
    x[0] = area / pdf(kR);
    x[1] = kR;
    for (std::size_t i = 1; i + 1 < kLayers; ++i) x[i + 1] = std::sqrt(-2.0 * std::log(area / x[i] + pdf(x[i])));
    x[kLayers] = 0.0;
    for (std::size_t i = 0; i <= kLayers; ++i) f[i] = pdf(x[i]);
  }
};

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
  /// Standard normal by the ziggurat method (G. Marsaglia and W. W. Tsang, "The Ziggurat Method
  /// for Generating Random Variables", J. Stat. Software 5(8), 2000; 256 layers). One 64-bit draw
  /// gives the layer (bits 0-7), the sign (bit 8) and the abscissa (bits 11-63), so the three are
  /// independent (the correlation J. A. Doornik, 2005, found when they share bits cannot arise).
  /// About 98.8 % of draws end at the first comparison; the rest test the layer's wedge against
  /// the density, or (base layer) draw from the tail beyond R by Marsaglia's 1964 method. It
  /// replaced the polar method, which spent a log, a sqrt and a division per pair: 72 instructions
  /// a normal against about 20, and the IMU draws 12 normals a sample.
  double normal() {
    for (;;) {
      const std::uint64_t b = next();
      const auto i = static_cast<std::size_t>(b & 0xFFU);
      const double sign = (b & 0x100U) != 0 ? -1.0 : 1.0;
      const double x = static_cast<double>(b >> 11) * 0x1.0p-53 * zig_->x[i];
      if (x < zig_->x[i + 1]) return sign * x;  // inside the layer's core rectangle: under the curve
      if (i == 0) return sign * tail();
      const double y = zig_->f[i] + uniform() * (zig_->f[i + 1] - zig_->f[i]);
      if (y < std::exp(-0.5 * x * x)) return sign * x;  // in the wedge and under the curve
    }
  }
  double normal(double sigma) { return sigma * normal(); }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  /// |x| beyond R, given it is (Marsaglia 1964): a = −ln(u₁)/R, c = −ln(u₂), accepted when 2c ≥ a².
  double tail() {
    for (;;) {
      const double a = -std::log(1.0 - uniform()) / ZigguratTable::kR;  // 1 − u ∈ (0, 1]: no log(0)
      const double c = -std::log(1.0 - uniform());
      if (2.0 * c >= a * a) return ZigguratTable::kR + a;
    }
  }
  std::uint64_t s_[4] = {1, 2, 3, 4};
  const ZigguratTable* zig_ = &ZigguratTable::instance();  // built before any draw, not on a real-time path
};

}  // namespace spheres::plant
