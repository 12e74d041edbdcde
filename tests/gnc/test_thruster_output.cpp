// The mixers' shared output stage (gnc/thruster_output.hpp): on-times from Eqs. 2.3-2.5 worked
// by hand here, the hold-open memory across periods, and the body wrench of Eq. 3.3.
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "spheres/gnc/thruster_output.hpp"
#include "spheres/math/constants.hpp"

using namespace spheres;

namespace {

VehicleModel flight() { return load_vehicle(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/flight.yaml"); }

}  // namespace

TEST_CASE("thruster forces become on-times by Eqs. 2.4/2.5, saturated and deadbanded", "[gnc][output]") {
  const VehicleModel v = flight();
  const double p = 0.1, phi = v.thrust, tau = v.solenoid_delay;
  gnc::ThrusterOutput out(15);
  ThrusterVector f = ThrusterVector::Zero();
  f[0] = 0.25 * phi;        // u = f p / φ + τ (Eq. 2.4), in ms
  f[1] = 2.0 * phi;         // beyond φ (p − τ) / p: the whole period
  f[2] = 0.05 * phi;        // u = 5 ms + τ: under the 15 ms minimum pulse when τ < 10 ms
  f[3] = 0.0;
  const auto on = out.on_times(f, v, p);
  CHECK(on[0] == static_cast<int>(std::lround(1000.0 * (0.25 * p + tau))));
  CHECK(on[1] == 100);
  CHECK(on[2] == (1000.0 * (0.05 * p + tau) < 15.0 ? 0 : static_cast<int>(std::lround(1000.0 * (0.05 * p + tau)))));
  CHECK(on[3] == 0);
  CHECK(gnc::ThrusterOutput::saturation_force(v, p) == Approx(phi * (p - tau) / p));
}

TEST_CASE("a thruster open for a whole period has no solenoid delay in the next (Eq. 2.3)", "[gnc][output]") {
  const VehicleModel v = flight();
  REQUIRE(v.solenoid_delay > 0.0005);  // the delay is at least a millisecond's half, so it shows
  const double p = 0.1;
  gnc::ThrusterOutput out;
  ThrusterVector f = ThrusterVector::Zero();
  f[4] = 5.0 * v.thrust;  // saturated: open the whole period
  REQUIRE(out.on_times(f, v, p)[4] == 100);
  f[4] = 0.5 * v.thrust;
  const int held = out.on_times(f, v, p)[4];
  CHECK(held == static_cast<int>(std::lround(1000.0 * 0.5 * p)));  // f p / φ, no τ
  const int fresh = out.on_times(f, v, p)[4];  // not held open any more: τ is back
  CHECK(fresh == static_cast<int>(std::lround(1000.0 * (0.5 * p + v.solenoid_delay))));
  f[4] = 5.0 * v.thrust;
  out.on_times(f, v, p);
  out.reset();  // a new maneuver: nothing counts as held open
  f[4] = 0.5 * v.thrust;
  CHECK(out.on_times(f, v, p)[4] == fresh);
}

TEST_CASE("the body wrench turns the global force by the estimated attitude (Eq. 3.3)", "[gnc][output]") {
  // 90° about global z: Θ(q) maps global x onto body −y (global → body rotates by the inverse).
  const double h = std::sqrt(0.5);
  const Quaternion q(0.0, 0.0, h, h);  // scalar last: (sin 45° ẑ, cos 45°)
  Vec6 c;
  c << 1.0, 0.0, 0.0, 0.1, 0.2, 0.3;
  const Vec6 w = gnc::body_wrench(q, c);
  CHECK(w[0] == Approx(0.0).margin(1e-12));
  CHECK(w[1] == Approx(-1.0));
  CHECK(w[2] == Approx(0.0).margin(1e-12));
  CHECK(w.tail<3>().isApprox(c.tail<3>()));  // the torque is commanded in body axes already
  // A quaternion off unit length gives the same wrench: it is normalised first.
  const Quaternion q2(0.0, 0.0, 2 * h, 2 * h);
  CHECK(gnc::body_wrench(q2, c).isApprox(w));
}
