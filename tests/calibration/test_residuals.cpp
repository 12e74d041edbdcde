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
