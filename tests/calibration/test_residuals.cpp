// The smoother's residuals against independent computations: the range residual's analytic
// Jacobians against central differences, the rotation helpers against the project's Θ(q)
// (Eq. A.12). (REQUIRE only: the Ceres headers bring glog, whose CHECK is not Catch's.)
#include <catch2/catch.hpp>

#include <cmath>

#include "../../src/estimation/calibration/residuals.hpp"
#include "spheres/math/quaternion.hpp"

using namespace spheres;
using namespace spheres::calibration;

namespace {

RangeObservation sample_observation() {
  RangeObservation o;
  o.tof = 1.234 / 344.5 + 25e-6;
  o.dt = 0.037;
  o.body_point = Vec3(0.06, -0.03, 0.102);
  o.face_normal = Vec3(0, 0, 1);
  o.gravity_term = Vec3(0.0, 0.0, -0.5 * 9.80665 * 0.037 * 0.037);
  o.bias = 0.0031;
  return o;
}

}  // namespace

TEST_CASE("rotate() is the body-to-global rotation: the transpose of the reference's Theta(q)", "[calibration]") {
  const Quaternion q = normalized(Quaternion(0.3, -0.5, 0.2, 0.78));
  const Vec3 s(0.1, -0.2, 0.3);
  double out[3];
  rotate(q.v.data(), s.data(), out);
  const Vec3 expected = theta(q).transpose() * s;  // Θ(q) turns global into body (Eq. A.12)
  for (int i = 0; i < 3; ++i) REQUIRE(out[i] == Approx(expected[i]).margin(1e-14));
}

TEST_CASE("multiply() composes rotations as R(a*b) = R(a) R(b)", "[calibration]") {
  const Quaternion a = normalized(Quaternion(0.1, 0.7, -0.2, 0.6)), b = normalized(Quaternion(-0.4, 0.1, 0.3, 0.85));
  double ab[4];
  multiply(a.v.data(), b.v.data(), ab);
  const Vec3 s(0.3, 0.2, -0.9);
  double rb[3], rab[3], expected[3];
  rotate(b.v.data(), s.data(), rb);
  rotate(a.v.data(), rb, expected);
  rotate(ab, s.data(), rab);
  for (int i = 0; i < 3; ++i) REQUIRE(rab[i] == Approx(expected[i]).margin(1e-14));
}

TEST_CASE("the range residual's analytic Jacobians equal central differences", "[calibration]") {
  const RangeObservation o = sample_observation();
  const double sigma = 0.002;
  RangeCost cost(&o, sigma);
  const Quaternion q = normalized(Quaternion(0.2, -0.1, 0.6, 0.7));
  double pv[6] = {0.9, 1.1, 0.8, 0.02, -0.03, 0.01};
  double qq[4] = {q.q1(), q.q2(), q.q3(), q.q4()};
  double beacon[4] = {0.0, 0.3, 1.8, 30e-6};
  double c = 344.9;
  double* blocks[4] = {pv, qq, beacon, &c};
  const int sizes[4] = {6, 4, 4, 1};
  double r = 0.0;
  double j0[6], j1[4], j2[4], j3[1];
  double* jac[4] = {j0, j1, j2, j3};
  REQUIRE(cost.Evaluate(blocks, &r, jac));
  REQUIRE(r * sigma == Approx(RangeCost::metres(o, pv, qq, beacon, c)).margin(1e-15));
  for (int b = 0; b < 4; ++b) {
    for (int k = 0; k < sizes[b]; ++k) {
      const double h = b == 2 && k == 3 ? 1e-9 : 1e-6;
      const double keep = blocks[b][k];
      double rp = 0.0, rm = 0.0;
      blocks[b][k] = keep + h;
      cost.Evaluate(blocks, &rp, nullptr);
      blocks[b][k] = keep - h;
      cost.Evaluate(blocks, &rm, nullptr);
      blocks[b][k] = keep;
      const double numeric = (rp - rm) / (2 * h);
      INFO("block " << b << " entry " << k);
      REQUIRE(jac[b][k] == Approx(numeric).epsilon(1e-5).margin(1e-4));
    }
  }
}

TEST_CASE("a pulse's residual block is robust per reception: Huber's cost and its exact gradient", "[calibration]") {
  // Two receptions of one pulse: one fits (r = 1 σ), one is an echo (r ≈ 40 σ). With Huber at
  // k = 3: ρ(r²) = r² inside, 2k|r| − k² outside (Ceres' HuberLoss(3) evaluated independently),
  // and ∂(½ρ)/∂θ = ½ρ'(r²) ∂(r²)/∂θ.
  const double sigma = 0.002, k = 3.0;
  std::vector<RangeObservation> obs(2, sample_observation());
  const Quaternion q = normalized(Quaternion(0.2, -0.1, 0.6, 0.7));
  double pv[6] = {0.9, 1.1, 0.8, 0.02, -0.03, 0.01};
  double qq[4] = {q.q1(), q.q2(), q.q3(), q.q4()};
  double beacon[4] = {0.0, 0.3, 1.8, 30e-6};
  double c = 344.9;
  const double r0 = RangeCost::metres(obs[0], pv, qq, beacon, c);
  obs[0].bias += r0 - sigma;          // residual exactly +1 σ
  obs[1].bias += r0 + 40.0 * sigma;   // residual −40 σ (an echo, read long)
  const std::vector<std::uint8_t> none(2, 0);
  RangeGroupCost group(obs.data(), 2, sigma, RobustKind::Huber, k, &none, 0);
  double* blocks[4] = {pv, qq, beacon, &c};
  double r[2];
  double j0[12], j1[8], j2[8], j3[2];
  double* jac[4] = {j0, j1, j2, j3};
  REQUIRE(group.Evaluate(blocks, r, jac));
  ceres::HuberLoss huber(k);
  for (int i = 0; i < 2; ++i) {
    const double raw = RangeCost::metres(obs[static_cast<std::size_t>(i)], pv, qq, beacon, c) / sigma;
    double rho[3];
    huber.Evaluate(raw * raw, rho);
    REQUIRE(r[i] * r[i] == Approx(rho[0]).epsilon(1e-12));  // the block's cost is the robust cost
    RangeCost single(&obs[static_cast<std::size_t>(i)], sigma);
    double rs = 0.0, s0[6], s1[4], s2[4], s3[1];
    double* sj[4] = {s0, s1, s2, s3};
    REQUIRE(single.Evaluate(blocks, &rs, sj));
    // Gradient of ½ r'² against ½ ρ'(r²) · 2 r ∂r/∂θ, for the position block.
    for (int m = 0; m < 6; ++m) REQUIRE(r[i] * j0[i * 6 + m] == Approx(rho[1] * rs * s0[m]).epsilon(1e-10).margin(1e-12));
  }
  REQUIRE(r[1] * r[1] < 0.2 * 40.0 * 40.0);  // the echo weighs a seventh of its least-squares cost (231 vs 1600)
  // A dropped reception contributes nothing.
  const std::vector<std::uint8_t> second(2, 1);
  RangeGroupCost dropped(obs.data(), 2, sigma, RobustKind::Huber, k, &second, 0);
  REQUIRE(dropped.Evaluate(blocks, r, jac));
  REQUIRE(r[0] == 0.0);
  REQUIRE(j0[0] == 0.0);
}
