// Controllers (4.3.3, B.3.2) and the mixer (4.3.4) on a fake context, and a closed loop on an
// ideal rigid body.
#include <cmath>

#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

Quaternion yaw(double a) { return from_axis_angle(Vec3::UnitZ(), a); }

/// Eq. 2.4 by hand: on-time [ms] for force f with thrust φ, period p, delay τ (no deadband).
int eq24_ms(double f, double phi, double p, double tau) {
  if (f <= 0.0) return 0;
  if (f >= phi * (p - tau) / p) return static_cast<int>(std::lround(p * 1000));
  return static_cast<int>(std::lround((f * p / phi + tau) * 1000));
}

std::vector<int> firing(const std::array<int, 12>& on) {
  std::vector<int> ids;
  for (int j = 0; j < 12; ++j)
    if (on[static_cast<std::size_t>(j)] > 0) ids.push_back(j + 1);
  return ids;
}

}  // namespace

TEST_CASE("control_position_pd: global force kp e_r + kd e_v toward the target, per-axis enables (B.3.2)",
          "[sci][controller]") {
  Builtins b;
  FakeSphere s;
  s.out.error.position = Vec3(0.10, -0.20, 0.05);  // target − state (find_error)
  s.out.error.velocity = Vec3(-0.01, 0.02, 0.0);
  s.estimate.attitude = yaw(1.0);  // force stays global whatever the attitude
  auto pd = b.make("control_position_pd", {{"gain_pos", {0.5}}, {"gain_vel", {2.0}}});
  const unsigned w = s.run(*pd);
  REQUIRE(w == sci::kWriteControl);
  const Vec3 f = s.out.control.head<3>();
  REQUIRE(f.x() == Approx(0.5 * 0.10 + 2.0 * -0.01));
  REQUIRE(f.y() == Approx(0.5 * -0.20 + 2.0 * 0.02));
  REQUIRE(f.z() == Approx(0.5 * 0.05));
  REQUIRE(f.dot(s.out.error.position) > 0.0);  // pushes toward the target
  REQUIRE(s.out.control.tail<3>().norm() == 0.0);  // writes only the force components (4.3.3)

  // Enable flags (ctrl.fEnablePosX..Z, fEnableVelX..Z): z position and x velocity off.
  auto masked = b.make("control_position_pd",
                       {{"gain_pos", {0.5}}, {"gain_vel", {2.0}}, {"enable_pos", {1, 1, 0}}, {"enable_vel", {0, 1, 1}}});
  s.out.control.setZero();
  s.run(*masked);
  REQUIRE(s.out.control[0] == Approx(0.5 * 0.10));
  REQUIRE(s.out.control[1] == Approx(0.5 * -0.20 + 2.0 * 0.02));
  REQUIRE(s.out.control[2] == 0.0);
}

TEST_CASE("control_attitude_nlpd: body torque about the error rotation axis, kp θ + kd ω_e", "[sci][controller]") {
  Builtins b;
  auto nlpd = b.make("control_attitude_nlpd", {{"gain_angle", {0.03}}, {"gain_rate", {0.06}}});
  FakeSphere s;
  // Current attitude yawed; the target is a further 0.4 rad about the *body* x axis.
  const Quaternion q = yaw(0.7);
  const Quaternion qd = compose(from_axis_angle(Vec3::UnitX(), 0.4), q);
  State target = at(Vec3::Zero(), qd);
  State state = at(Vec3::Zero(), q);
  state.rate = Vec3(0.0, 0.01, -0.02);
  s.out.error = sci::find_error(target, state);
  REQUIRE(s.run(*nlpd) == sci::kWriteControl);
  const Vec3 tau = s.out.control.tail<3>();
  REQUIRE(tau.x() == Approx(0.03 * 0.4));
  REQUIRE(tau.y() == Approx(0.06 * -0.01));
  REQUIRE(tau.z() == Approx(0.06 * 0.02));
  REQUIRE(s.out.control.head<3>().norm() == 0.0);  // torque only

  // Non-linear: the proportional term is the angle itself (2.0 rad), not 2 sin(θ/2). (2.0 rad
  // demands kp/kd·2.0 = 1 rad/s, beyond the default max_rate: lift the limit to see the bare law.)
  auto unlimited = b.make("control_attitude_nlpd", {{"gain_angle", {0.03}}, {"gain_rate", {0.06}}, {"max_rate", {10.0}}});
  s.out.error = sci::find_error(at(Vec3::Zero(), from_axis_angle(Vec3(0, 1, 1), 2.0)), at(Vec3::Zero()));
  s.run(*unlimited);
  REQUIRE((s.out.control.tail<3>() - 0.03 * 2.0 * Vec3(0, 1, 1).normalized()).norm() < 1e-12);

  // The short way round: 350° about +z is −10°; q and −q are the same attitude.
  for (double sign : {1.0, -1.0}) {
    Quaternion far = from_axis_angle(Vec3::UnitZ(), 350.0 * kPi / 180.0);
    far.v *= sign;
    s.out.error = sci::find_error(at(Vec3::Zero(), far), at(Vec3::Zero()));
    s.run(*nlpd);
    REQUIRE(s.out.control[5] == Approx(-0.03 * 10.0 * kPi / 180.0));
  }
}

TEST_CASE("mix_simple: Θ(q), M (Eq. 2.24), Table 2.4 thrusters and Eq. 2.4 on-times", "[sci][mixer]") {
  Builtins b;
  const VehicleModel& v = flight();
  const double phi = v.thrust, p = 0.1, tau = v.solenoid_delay;
  REQUIRE(tau == Approx(0.005));
  FakeSphere s;
  auto mix = b.make("mix_simple", {{"min_pulse_ms", {15}}});

  // +x global force at the identity attitude: pairs (1,7) and (2,8) share it → thrusters 1, 2.
  s.out.control << 0.05, 0, 0, 0, 0, 0;
  REQUIRE(s.run(*mix) == sci::kWriteOnTimes);
  REQUIRE(firing(s.out.on_times_ms) == std::vector<int>{1, 2});
  REQUIRE(s.out.on_times_ms[0] == eq24_ms(0.025, phi, p, tau));
  REQUIRE(s.out.on_times_ms[0] == 31);  // 0.025/0.097·100 ms + 5 ms = 30.8 ms

  // Yawed +90°: global +x is body −y (Θ(q) e_x) → the −y thrusters 9, 10.
  mix->reset();
  s.estimate.attitude = yaw(kPi / 2);
  s.run(*mix);
  REQUIRE(firing(s.out.on_times_ms) == std::vector<int>{9, 10});
  REQUIRE(s.out.on_times_ms[8] == 31);

  // Pure +z torque: thrusters 3 and 10 (Table 2.4, Eq. 2.27), each f = ½ m_z / r.
  mix->reset();
  s.estimate.attitude = Quaternion::identity();
  s.out.control << 0, 0, 0, 0, 0, 0.002;
  s.run(*mix);
  REQUIRE(firing(s.out.on_times_ms) == std::vector<int>{3, 10});
  REQUIRE(s.out.on_times_ms[2] == eq24_ms(0.5 * 0.002 / 0.097, phi, p, tau));

  // Minimum pulse: 31 ms survives 15 ms, not 35 ms; a tiny force gives nothing.
  auto mix35 = b.make("mix_simple", {{"min_pulse_ms", {35}}});
  s.out.control << 0.05, 0, 0, 0, 0, 0;
  s.run(*mix35);
  REQUIRE(firing(s.out.on_times_ms).empty());
  mix->reset();
  s.out.control << 0.001, 0, 0, 0, 0, 0;  // 0.5 mN → 0.5 ms + 5 ms < 15 ms
  s.run(*mix);
  REQUIRE(firing(s.out.on_times_ms).empty());

  // Saturation at the period (Eq. 2.4), at 25 Hz as well.
  mix->reset();
  s.out.control << 1.0, 0, 0, 0, 0, 0;
  s.run(*mix);
  REQUIRE(s.out.on_times_ms[0] == 100);
  s.period = 0.04;
  mix->reset();
  s.run(*mix);
  REQUIRE(s.out.on_times_ms[0] == 40);
}

TEST_CASE("mix_simple: a thruster held open a whole period has no delay in the next (Eq. 2.3)", "[sci][mixer]") {
  Builtins b;
  const double phi = flight().thrust;
  FakeSphere s;
  auto mix = b.make("mix_simple", {{"min_pulse_ms", {10}}});
  mix->reset();
  s.out.control << 1.0, 0, 0, 0, 0, 0;
  s.run(*mix);
  REQUIRE(s.out.on_times_ms[0] == 100);
  s.out.control << 0.05, 0, 0, 0, 0, 0;
  s.run(*mix);
  REQUIRE(s.out.on_times_ms[0] == eq24_ms(0.025, phi, 0.1, 0.0));  // τ = 0: valve already open
  REQUIRE(s.out.on_times_ms[0] == 26);
  s.run(*mix);
  REQUIRE(s.out.on_times_ms[0] == 31);  // closed at the end of the last period: τ again
}

TEST_CASE("closed loop: regulate_specified + nlpd + pd + mix_simple converge on the flight sphere", "[sci][controller][loop]") {
  Builtins b;
  const sci::HousekeepingGains g;
  auto m = b.maneuver({{"regulate_specified", {{"position", {1.0, 1.0, 1.0}}, {"quaternion", {0, 0, 0, 1}}}},
                       {"control_attitude_nlpd", {{"gain_angle", {g.gain_angle}}, {"gain_rate", {g.gain_rate}}}},
                       {"control_position_pd", {{"gain_pos", {g.gain_pos}}, {"gain_vel", {g.gain_vel}}}},
                       {"mix_simple", {{"min_pulse_ms", {10}}}},
                       {"terminate_hold_pos", {{"threshold", {0.02}}, {"hold_time", {3.0}}}}});
  State start = at(Vec3(0.8, 1.2, 1.1), from_axis_angle(Vec3(1, 2, 3), 1.2));
  start.rate = Vec3(0.05, -0.05, 0.1);
  IdealPlant plant(flight(), start);
  FakeSphere s;
  m.reset();
  double terminated_at = -1.0;
  for (int k = 0; k < 1200 && terminated_at < 0; ++k) {
    s.estimate = plant.state();
    s.maneuver_time = s.test_time = k * 0.1;
    s.run(m);
    if (s.out.terminate) terminated_at = s.maneuver_time;
    plant.fly(s.out.on_times_ms, 100);
  }
  INFO("final position " << plant.state().position.transpose() << ", attitude " << plant.state().attitude.v.transpose());
  REQUIRE(terminated_at > 3.0);
  REQUIRE(terminated_at < 60.0);
  REQUIRE((plant.state().position - Vec3(1, 1, 1)).norm() < 0.02);
  REQUIRE(rotation_angle(plant.state().attitude) < 8.0 * kPi / 180.0);
  REQUIRE(plant.state().velocity.norm() < 0.01);
}

TEST_CASE("mix_simple keeps its mixing matrix only while the thruster geometry stays the same", "[sci][mixer]") {
  Builtins b;
  FakeSphere s;
  auto mix = b.make("mix_simple", {{"min_pulse_ms", {15}}});
  s.out.control << 0.05, 0, 0, 0, 0, 0;
  s.run(*mix);
  REQUIRE(firing(s.out.on_times_ms) == std::vector<int>{1, 2});
  // The same module on a vehicle whose thrusters 1/7 and 2/8 swap places with 3/9 and 4/10 (the
  // x pairs now push along y and back): it must mix with that vehicle's M, as a new module does.
  VehicleModel turned = flight();
  for (int j : {0, 1, 6, 7}) std::swap(turned.thrusters[static_cast<std::size_t>(j)], turned.thrusters[static_cast<std::size_t>(j + 2)]);
  for (auto& t : turned.thrusters) t.id = 0;
  s.vehicle = &turned;
  mix->reset();
  s.run(*mix);
  const auto reused = s.out.on_times_ms;
  auto fresh = b.make("mix_simple", {{"min_pulse_ms", {15}}});
  s.run(*fresh);
  CHECK(reused == s.out.on_times_ms);
  CHECK(firing(reused) != std::vector<int>{1, 2});  // the swap changed which thrusters push +x
  // And back on the flight vehicle: its own matrix again.
  s.vehicle = &flight();
  mix->reset();
  s.run(*mix);
  CHECK(firing(s.out.on_times_ms) == std::vector<int>{1, 2});
}
