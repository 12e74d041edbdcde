// Deterministic random inputs for property tests (fixed seeds: the same draws every run).
#pragma once

#include <cmath>
#include <random>

#include "spheres/math/quaternion.hpp"

namespace spheres::test {

class Random {
 public:
  explicit Random(unsigned seed) : rng_(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  Vec3 vec3(double scale = 1.0) { return {uniform(-scale, scale), uniform(-scale, scale), uniform(-scale, scale)}; }
  /// Uniformly distributed unit quaternion (normalised 4-D Gaussian), either sign of q4.
  Quaternion unit_quaternion() {
    std::normal_distribution<double> n(0.0, 1.0);
    Vec4 v(n(rng_), n(rng_), n(rng_), n(rng_));
    return Quaternion(v / v.norm());
  }

 private:
  std::mt19937_64 rng_;
};

}  // namespace spheres::test
