// control_attitude_nlpd's rate limit: the angle term kp·θ·n alone demands the
// rate at which it balances the rate term, (kp/kd)·θ; max_rate caps that demand so that slews stay
// inside the gyros' ±50°/s (Section 3.2.1). On a fake context, then a 180° yaw of the flight
// sphere on the ideal rigid body with the shipped gains.
#include <cmath>

#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

constexpr double kp = 0.03, kd = 0.06;  // config/tests/example1_waypoints.yaml

State error_about_z(double angle, double rate_z) {
  State target = at(Vec3::Zero(), from_axis_angle(Vec3::UnitZ(), angle));
  State state = at(Vec3::Zero());
  state.rate = Vec3(0.0, 0.0, rate_z);
  return sci::find_error(target, state);
}

struct Slew {
  double peak_rate = 0.0;    ///< largest |ω| [rad/s]
  double final_angle = 0.0;  ///< attitude error at the end [rad]
};

// regulate_specified(180° about z) + nlpd + mix_simple on the ideal plant, 10 Hz, 60 s.
Slew fly_half_turn(const std::vector<std::pair<std::string, std::vector<double>>>& nlpd_params) {
  Builtins b;
  const Quaternion target(0.0, 0.0, 1.0, 0.0);
  auto m = b.maneuver({{"regulate_specified", {{"position", {1.0, 1.0, 1.0}}, {"quaternion", {0, 0, 1, 0}}}},
                       {"control_attitude_nlpd", nlpd_params},
                       {"mix_simple", {{"min_pulse_ms", {15}}}},
                       {"terminate_elapsed", {{"time", {1000.0}}}}});
  IdealPlant plant(flight(), at(Vec3(1.0, 1.0, 1.0)));
  FakeSphere s;
  m.reset();
  Slew out;
  for (int k = 0; k < 600; ++k) {
    s.estimate = plant.state();
    s.maneuver_time = s.test_time = k * 0.1;
    s.run(m);
    plant.fly(s.out.on_times_ms, 100);
    out.peak_rate = std::max(out.peak_rate, plant.state().rate.norm());
  }
  out.final_angle = rotation_angle(attitude_error(target, plant.state().attitude));
  return out;
}

}  // namespace

TEST_CASE("control_attitude_nlpd: the angle term never demands more than max_rate", "[sci][controller][rate_limit]") {
  Builtins b;
  FakeSphere s;
  SECTION("default 0.6 rad/s: a half turn at rest asks for kd·0.6, not kp·π") {
    auto nlpd = b.make("control_attitude_nlpd", {{"gain_angle", {kp}}, {"gain_rate", {kd}}});
    s.out.error = error_about_z(kPi, 0.0);
    s.run(*nlpd);
    // Unlimited the torque would be kp·π = 0.094 N m, a rate demand kp·π/kd = 1.57 rad/s.
    REQUIRE(s.out.control[5] == Approx(kd * 0.6));
    // Cruising at 0.6 rad/s toward the target the two terms cancel: no further acceleration.
    s.out.error = error_about_z(kPi, 0.6);
    s.run(*nlpd);
    REQUIRE(s.out.control[5] == Approx(0.0).margin(1e-15));
    // Faster than the limit it brakes, kd·(0.6 − ω).
    s.out.error = error_about_z(kPi, 0.8);
    s.run(*nlpd);
    REQUIRE(s.out.control[5] == Approx(kd * (0.6 - 0.8)));
  }
  SECTION("inside the limit the law is unchanged") {
    auto nlpd = b.make("control_attitude_nlpd", {{"gain_angle", {kp}}, {"gain_rate", {kd}}});
    // θ = 1.0 rad demands kp/kd·1.0 = 0.5 rad/s < 0.6.
    s.out.error = error_about_z(1.0, 0.1);
    s.run(*nlpd);
    REQUIRE(s.out.control[5] == Approx(kp * 1.0 - kd * 0.1));
  }
  SECTION("the limit keeps the error axis and honours a table's value") {
    auto nlpd = b.make("control_attitude_nlpd", {{"gain_angle", {kp}}, {"gain_rate", {kd}}, {"max_rate", {0.3}}});
    const Vec3 axis = Vec3(1.0, -2.0, 2.0).normalized();
    s.out.error = sci::find_error(at(Vec3::Zero(), from_axis_angle(axis, 2.5)), at(Vec3::Zero()));
    s.run(*nlpd);
    const Vec3 tau = s.out.control.tail<3>();
    // The angle term is kp·θ_max·n with θ_max = max_rate·kd/kp: its rate demand is exactly 0.3.
    REQUIRE((tau - kd * 0.3 * axis).norm() < 1e-12);
    REQUIRE(tau.norm() / kd == Approx(0.3));
  }
}

TEST_CASE("control_attitude_nlpd: a 180° yaw with the shipped gains stays inside the gyro range",
          "[sci][controller][rate_limit][loop]") {
  const double range = flight().imu.gyro_range;
  REQUIRE(range == Approx(50.0 * kPi / 180.0));  // Section 3.2.1: ±50°/s
  // Unlimited (the reference's law): the demand kp·π/kd = 1.57 rad/s drives the rate past the range.
  const Slew free = fly_half_turn({{"gain_angle", {kp}}, {"gain_rate", {kd}}, {"max_rate", {10.0}}});
  INFO("unlimited: peak " << free.peak_rate << " rad/s");
  REQUIRE(free.peak_rate > range);
  // The default limit: the rate stays within 10 % of 0.6 rad/s, below the range, and the turn
  // still completes (π at 0.6 rad/s is 5.2 s of cruise).
  const Slew limited = fly_half_turn({{"gain_angle", {kp}}, {"gain_rate", {kd}}});
  INFO("limited: peak " << limited.peak_rate << " rad/s, final error " << limited.final_angle << " rad");
  REQUIRE(limited.peak_rate <= 1.1 * 0.6);
  REQUIRE(limited.peak_rate < range);
  REQUIRE(limited.final_angle < 2.0 * kPi / 180.0);
}
