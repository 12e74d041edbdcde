// Thrusters (Section 2.2) through the flight computer's hardware interface: the Δv of one pulse,
// the force profile, propellant accounting, and injected faults.
#include <cmath>

#include <catch2/catch.hpp>

#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

constexpr double kG0 = 9.80665;

// Opens the thrusters in `mask` at the next tick for `on_ms` milliseconds, then closes them.
void pulse(plant::Plant& p, int sphere, std::uint16_t mask, int on_ms) {
  hal::Hardware& hw = p.hardware(sphere);
  const hal::Millis start = p.tick();
  hw.set_valves({start, mask});
  hw.set_valves({start + on_ms, 0});
}

}  // namespace

TEST_CASE("one pulse of on-time u gives Δv = φ(u − τ)/m (Eq. 2.3)", "[plant][thrusters]") {
  for (int u_ms : {10, 20, 50, 100, 200}) {
    plant::Plant p(test::scenario("plant_one_sphere.yaml"));  // with the default thrust scatter
    const auto& v = p.scenario().spheres[0].vehicle;
    const Vec3 v0 = p.truth(1).velocity;
    pulse(p, 1, 0b11, u_ms);  // thrusters 1 and 2: both +x, their torques cancel
    p.run_until(0.5);
    const double phi = p.thrusters(1).thrust(1) + p.thrusters(1).thrust(2);  // this unit's actual forces
    const double expected = phi * (u_ms * 1e-3 - v.solenoid_delay) / v.mass;
    const double dv = (p.truth(1).velocity - v0).x();
    INFO("u = " << u_ms << " ms: Δv = " << dv << ", expected " << expected);
    REQUIRE(dv == Approx(expected).epsilon(0.02));
    REQUIRE(std::fabs((p.truth(1).velocity - v0).y()) < 1e-6 * std::fabs(dv));
    // This unit's scatter makes the two forces unequal: the difference spins it about body y,
    // ω_y = r (φ1 − φ2)(u − τ) / I_yy with r = 9.7 cm (Table 2.3).
    const double wy = 0.097 * (p.thrusters(1).thrust(1) - p.thrusters(1).thrust(2)) * (u_ms * 1e-3 - v.solenoid_delay) /
                      v.inertia(1, 1);
    REQUIRE(p.truth(1).rate.y() == Approx(wy).epsilon(0.03));
  }
}

TEST_CASE("a pulse shorter than τ produces nothing, a valve held open has no second delay", "[plant][thrusters]") {
  plant::Plant p(test::noise_free(test::scenario("plant_one_sphere.yaml")));
  const auto& v = p.scenario().spheres[0].vehicle;
  pulse(p, 1, 0b11, 4);  // 4 ms < τ = 5 ms
  p.run_until(0.1);
  REQUIRE(p.truth(1).velocity.norm() < 1e-15);
  REQUIRE(p.thrusters(1).valve_open_seconds(1) == Approx(0.004));
  // Two back-to-back commands that keep the valve open act as one long pulse: one delay only.
  hal::Hardware& hw = p.hardware(1);
  const hal::Millis t = p.tick();
  hw.set_valves({t, 0b11});
  hw.set_valves({t + 100, 0b11});  // next control period: still open
  hw.set_valves({t + 200, 0});
  p.run_until(0.6);
  const double expected = 2 * v.thrust * (0.2 - v.solenoid_delay) / v.mass;
  REQUIRE(p.truth(1).velocity.x() == Approx(expected).epsilon(0.005));
}

TEST_CASE("propellant: CO2 mass follows impulse / (Isp g0), mass and inertia decrease", "[plant][thrusters]") {
  plant::Plant p(test::noise_free(test::scenario("plant_one_sphere.yaml")));
  const auto& v = p.scenario().spheres[0].vehicle;
  pulse(p, 1, 0x0FFF, 2000);  // all twelve for 2 s (forces cancel in pairs)
  p.run_until(2.5);
  const auto& tb = p.thrusters(1);
  double impulse = 0.0;
  for (int id = 1; id <= 12; ++id) {
    REQUIRE(tb.valve_open_seconds(id) == Approx(2.0));
    impulse += tb.impulse(id);
  }
  REQUIRE(tb.total_valve_open_seconds() == Approx(24.0));
  REQUIRE(impulse == Approx(12 * v.thrust * (2.0 - v.solenoid_delay)).epsilon(1e-3));
  const double used = impulse / (v.propellant.specific_impulse * kG0);
  REQUIRE(tb.propellant_used() == Approx(used).epsilon(1e-9));
  REQUIRE(tb.mass() == Approx(v.mass - used));
  REQUIRE(tb.inertia()(0, 0) < v.inertia(0, 0));
  REQUIRE(p.truth(1).velocity.norm() < 1e-9);  // opposed pairs cancel exactly without scatter
}

TEST_CASE("stuck-open thruster drifts as an independent rigid-body integration predicts", "[plant][thrusters][faults]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  sc.spheres[0].faults.push_back({1, plant::FaultType::StuckOpen, 1.0, 0.0});
  plant::Plant p(sc);
  const auto& v = sc.spheres[0].vehicle;
  p.run_until(2.0);  // nobody commands anything: thruster 1 fires all the same

  // Reference: body-fixed force φ d_1 at p_1 (delay τ, then constant), RK4 on position, velocity,
  // Euler's equations and the quaternion (A.27).
  const Thruster& th = v.thruster(1);
  const Vec3 F = v.thrust * th.direction, M = th.position.cross(F);
  const Mat3 I = v.inertia, Ii = I.inverse();
  Vec3 r = sc.spheres[0].initial.position, vel = Vec3::Zero(), w = Vec3::Zero();
  Quaternion q = sc.spheres[0].initial.attitude;
  const double h = 1e-4;
  for (double t = v.solenoid_delay; t < 2.0 - 1e-12; t += h) {  // τ: the effective delay
    // Mass changes by under 0.1 % over 2 s of one thruster; the reference ignores it.
    auto acc = [&](const Quaternion& qq) { return Vec3(theta(qq).transpose() * F / v.mass); };
    auto wdot = [&](const Vec3& ww) { return Vec3(Ii * (M - ww.cross(I * ww))); };
    auto qdot = [&](const Vec3& ww, const Vec4& qq) { return Vec4(0.5 * omega_matrix(ww) * qq); };
    const Vec3 a1 = acc(q), w1 = wdot(w);
    const Vec4 q1 = qdot(w, q.v);
    const Quaternion qm1(q.v + 0.5 * h * q1);
    const Vec3 a2 = acc(qm1), w2 = wdot(w + 0.5 * h * w1);
    const Vec4 q2 = qdot(w + 0.5 * h * w1, qm1.v);
    const Quaternion qm2(q.v + 0.5 * h * q2);
    const Vec3 a3 = acc(qm2), w3 = wdot(w + 0.5 * h * w2);
    const Vec4 q3 = qdot(w + 0.5 * h * w2, qm2.v);
    const Quaternion qe(q.v + h * q3);
    const Vec3 a4 = acc(qe), w4 = wdot(w + h * w3);
    const Vec4 q4 = qdot(w + h * w3, qe.v);
    r += h * vel + h * h / 6.0 * (a1 + a2 + a3);
    vel += h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4);
    w += h / 6.0 * (w1 + 2 * w2 + 2 * w3 + w4);
    q = normalized(Quaternion(q.v + h / 6.0 * (q1 + 2 * q2 + 2 * q3 + q4)));
  }
  const plant::BodyState& b = p.truth(1);
  INFO("plant r " << b.position.transpose() << " ref " << r.transpose() << "; ω " << b.rate.transpose() << " ref "
                  << w.transpose());
  REQUIRE((b.position - r).norm() < 0.02 * (r - sc.spheres[0].initial.position).norm());
  REQUIRE((b.rate - w).norm() < 0.02 * w.norm());
  REQUIRE(b.rate.norm() > 0.5);  // a single thruster spins the sphere up: ~0.78 rad/s after 2 s
}

TEST_CASE("stuck-closed and weak thrusters", "[plant][thrusters][faults]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  sc.spheres[0].faults.push_back({1, plant::FaultType::StuckClosed, 1.0, 0.0});
  sc.spheres[0].faults.push_back({2, plant::FaultType::Weak, 0.5, 0.0});
  plant::Plant p(sc);
  const auto& v = sc.spheres[0].vehicle;
  pulse(p, 1, 0b11, 105);
  p.run_until(0.3);
  REQUIRE(p.thrusters(1).valve_open_seconds(1) == 0.0);  // commanded, never opened
  REQUIRE(p.thrusters(1).impulse(1) == 0.0);
  const double expected = 0.5 * v.thrust * 0.1 / v.mass;  // thruster 2 at half force for u − τ
  REQUIRE(p.truth(1).velocity.x() == Approx(expected).epsilon(0.01));
  // A fault with a start time acts only from then on.
  auto sc2 = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  sc2.spheres[0].faults.push_back({3, plant::FaultType::StuckOpen, 1.0, 1.0});
  plant::Plant p2(sc2);
  p2.run_until(0.99);
  REQUIRE(p2.thrusters(1).valve_open_seconds(3) == 0.0);
  p2.run_until(1.5);
  REQUIRE(p2.thrusters(1).valve_open_seconds(3) == Approx(0.5).margin(0.0015));
}

TEST_CASE("valves switch at their commanded millisecond and the plant logs it", "[plant][thrusters]") {
  plant::Plant p(test::noise_free(test::scenario("plant_one_sphere.yaml")));
  hal::Hardware& hw = p.hardware(1);
  hw.set_valves({10, 0b100});
  hw.set_valves({35, 0});
  p.run_until(0.05);
  const auto log = p.valve_log(1);
  REQUIRE(log.size() == 2);
  REQUIRE(log[0].applied_ms == 10);
  REQUIRE(log[0].mask == 0b100);
  REQUIRE(log[1].applied_ms == 35);
  REQUIRE(p.thrusters(1).valve_open_seconds(3) == Approx(0.025));
  // A command for a past millisecond applies at the next tick.
  hw.set_valves({5, 0b1});
  p.step();
  REQUIRE(p.valve_log(1).back().applied_ms == 50);
}

TEST_CASE("an empty tank pushes nothing, opens no valve and stops the firing count, from the step it ran dry", "[plant][thrusters]") {
  // The count of firing seconds used to go on growing with an empty tank. A valve held
  // open across the moment the tank runs dry must end its pulse there, with no thrust after it.
  plant::Plant p(test::noise_free(test::scenario("plant_one_sphere.yaml")));
  const plant::ThrusterBank& bank = p.thrusters(1);
  const auto& v = p.scenario().spheres[0].vehicle;
  const double phi = bank.thrust(1) + bank.thrust(2);
  // Seconds at full force that empty the tank: m_prop Isp g0 / φ (2.1.1; ∫F dt = Isp g0 Δm).
  const double dry_after = v.propellant.initial_mass * v.propellant.specific_impulse * kG0 / phi;
  REQUIRE(bank.empty_at() < 0.0);
  p.hardware(1).set_valves({p.tick(), 0b11});  // thrusters 1 and 2 held open, no further command
  p.run_until(dry_after + 5.0);
  INFO("full force would empty the tank after " << dry_after << " s; it ran dry at " << bank.empty_at() << " s");
  REQUIRE(bank.propellant_remaining() <= 0.0);
  // Held open, the force ramps up after τ − rise/2 and then stays at φ: dry at τ + ... ≈ dry_after.
  REQUIRE(bank.empty_at() == Approx(dry_after + v.solenoid_delay).margin(0.01));
  REQUIRE(bank.valve_mask() == 0);
  const double open_at_dry = bank.valve_open_seconds(1);
  const double impulse_at_dry = bank.impulse(1) + bank.impulse(3);
  p.hardware(1).set_valves({p.tick(), 0b111111111111});  // every valve: nothing opens, nothing pushes
  p.run_until(dry_after + 10.0);
  REQUIRE(bank.valve_mask() == 0);
  REQUIRE(bank.valve_open_seconds(1) == open_at_dry);
  REQUIRE(bank.valve_open_seconds(1) == Approx(bank.empty_at()).margin(0.002));  // open from 0 until dry
  // No force after it (the sphere itself has long met a wall: its velocity tells nothing here).
  REQUIRE(bank.impulse(1) + bank.impulse(3) == impulse_at_dry);
  REQUIRE(bank.impulse(1) == Approx(v.propellant.initial_mass * v.propellant.specific_impulse * kG0 * bank.thrust(1) / phi).epsilon(1e-9));
}

TEST_CASE("a pulse's steady part pushes the same thrusts bit for bit every step, and says when that ends",
          "[plant][thrusters][powered]") {
  // What the world's powered stretches rely on (ThrusterBank::steady_until, forces_repeated): once
  // every open valve is fully up and no closed one's thrust is falling, each step's thrusts are
  // exactly φ_j (the level integral over a step is the step itself), whatever the step's start.
  const plant::PlantScenario sc = test::scenario("plant_one_sphere.yaml");
  const plant::SphereSetup& s = sc.spheres[0];
  std::array<double, kThrusterCount> scatter{};
  scatter[0] = 0.03;
  scatter[6] = -0.02;
  plant::ThrusterFault stuck;
  stuck.thruster = 5;
  stuck.type = plant::FaultType::StuckOpen;
  stuck.at = 0.2005;
  plant::ThrusterBank bank(s.vehicle, s.hardware, scatter, {stuck});
  const double up = s.vehicle.solenoid_delay + 0.5 * s.vehicle.rise_time;  // both valves fully up from here
  bank.command(0b1000001, 0.0);  // thrusters 1 and 7
  std::array<double, kThrusterCount> f{};
  int repeated = 0;
  for (int k = 0; k < 200; ++k) {
    const double t0 = k * 1e-3, t1 = t0 + 1e-3;
    const double until = bank.steady_until(t0);
    REQUIRE(bank.forces(t0, t1, f));
    if (t0 < up) {
      CHECK(until == t0);  // still rising: not steady
      continue;
    }
    CHECK(until == 0.2005);  // steady up to the stuck-open fault, not yet applied
    CHECK(f[0] == bank.thrust(1));  // exactly φ_1 = φ (1 + 0.03)
    CHECK(f[6] == bank.thrust(7));
    CHECK(f[1] == 0.0);
    if (bank.forces_repeated()) ++repeated;
  }
  CHECK(repeated > 150);
  CHECK(bank.thrust(1) == Approx(s.vehicle.thrust * 1.03).epsilon(1e-15));
  // The fault opens thruster 5 at 0.2005 s: the step that applies it is no repeat, and its
  // thruster 5 rises from there.
  REQUIRE(bank.forces(0.2005, 0.2015, f));
  CHECK_FALSE(bank.forces_repeated());
  CHECK(f[4] < bank.thrust(5));
  // A command closes thruster 7: its thrust falls over the valve fall time (not steady meanwhile),
  // and none is repeated in the step of the change.
  bank.command(0b0010001, 0.25);
  CHECK(bank.steady_until(0.25) == 0.25);
  REQUIRE(bank.forces(0.25, 0.251, f));
  CHECK_FALSE(bank.forces_repeated());
  CHECK(f[6] > 0.0);
  CHECK(f[6] < bank.thrust(7));
}

TEST_CASE("no powered stretch starts where the pulse's torque could take a gyro to its range inside it",
          "[plant][thrusters][powered]") {
  // Inside a stretch the IMU takes the stretch whole and clips nothing (a stretch starts only
  // while every gyro signal is 0.01 rad/s inside its range). Under a torque the rate also turns by
  // up to |J⁻¹T| over the stretch's 10 steps: a sphere spinning 0.015 rad/s short of the gyros'
  // range about x flies its z couple (thrusters 3 and 10) step by step; far from it, in stretches.
  auto steady_steps_in_stretches = [](double rate) {
    auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
    sc.spheres[0].initial.rate = Vec3(rate, 0.0, 0.0);
    plant::Plant p(sc);
    const hal::Millis start = p.tick() + 1;
    p.hardware(1).set_valves({start, static_cast<std::uint16_t>((1U << 2) | (1U << 9))});
    p.hardware(1).set_valves({start + 100, 0});
    int stretched = 0;
    while (p.tick() < start + 100) {
      p.step();
      if (p.tick() > start + 10 && p.tick() < start + 90 && p.world().stepped_quietly(0)) ++stretched;
    }
    return stretched;
  };
  const double range = test::scenario("plant_one_sphere.yaml").spheres[0].vehicle.imu.gyro_range;
  CHECK(steady_steps_in_stretches(0.3) > 60);
  CHECK(steady_steps_in_stretches(range - 0.015) == 0);
}
