// Propellant leaves from the tank: mass, centre of mass and inertia of full,
// half and empty tanks against hand computations, the tank key's validation, a plant that burns
// half its tank (the geometric centre stays put while the centre of mass moves, and a pure torque
// then spins it per the new inertia), and the plant's step allocating nothing.
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "../support/alloc_guard.hpp"
#include "../support/config_error.hpp"
#include "../support/temp_file.hpp"
#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

const std::string kFlight = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/flight.yaml";

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  REQUIRE(pos != std::string::npos);
  return s.replace(pos, from.size(), to);
}

// Independent route: every part's inertia about the geometric centre O (I_O = I_c + m S(c)), the
// propellant cylinder integrated numerically (midpoint rule over its volume, not the closed
// form), summed, then moved to the centre of mass.
Mat3 S(const Vec3& d) { return d.squaredNorm() * Mat3::Identity() - d * d.transpose(); }

Mat3 cylinder_by_quadrature(const PropellantTank& t, double m) {
  // Local frame: e3 along the axis.
  const Vec3 e3 = t.axis.normalized();
  const Vec3 e1 = (std::fabs(e3.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(e3).normalized();
  const Vec3 e2 = e3.cross(e1);
  const int n = 80;
  Mat3 sum = Mat3::Zero();
  int count = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x = t.radius * (-1.0 + (2.0 * i + 1.0) / n), y = t.radius * (-1.0 + (2.0 * j + 1.0) / n);
      if (x * x + y * y > t.radius * t.radius) continue;
      for (int k = 0; k < n; ++k) {
        const double z = t.length * (-0.5 + (k + 0.5) / n);
        sum += S(x * e1 + y * e2 + z * e3);
        ++count;
      }
    }
  return m * sum / count;
}

struct Expected {
  double mass;
  Vec3 com;
  Mat3 inertia;
};

Expected by_hand(const VehicleModel& v, double propellant) {
  const PropellantTank& t = v.propellant.tank;
  const double full = v.propellant.initial_mass;
  const Mat3 io_wet = v.inertia + v.mass * S(v.center_of_mass);
  const Mat3 io_prop_full = cylinder_by_quadrature(t, full) + full * S(t.center);
  const Mat3 io_prop = cylinder_by_quadrature(t, propellant) + propellant * S(t.center);
  Expected e;
  e.mass = v.mass - full + propellant;
  e.com = (v.mass * v.center_of_mass - full * t.center + propellant * t.center) / e.mass;
  e.inertia = io_wet - io_prop_full + io_prop - e.mass * S(e.com);
  return e;
}

}  // namespace

TEST_CASE("mass properties of a full, half and empty tank: hand figures and the parallel-axis theorem",
          "[plant][propellant]") {
  const VehicleModel v = load_vehicle(kFlight);
  const double full = v.propellant.initial_mass;
  REQUIRE(full == 0.172);

  // Shipped flight sphere (tank along z, centroid at z = −15 mm, bore 45 mm, length 160 mm), by hand:
  // cylinder about its centroid, full: Jxx = Jyy = m (3r² + L²)/12 = 3.8412e-4, Jzz = m r²/2 =
  // 4.3538e-5 kg m²; dry part: m = 3.428 kg, c_z = 0.172·0.015/3.428 = 0.75263 mm,
  // Jxx = 0.0230 − 3.8412e-4 − 0.172·0.015² − 3.428·(7.5263e-4)² = 0.022570656.
  struct Row {
    double propellant, mass, com_z, ixx, iyy, izz, old_ixx;
  };
  const Row rows[] = {
      {full, 3.600, 0.0, 0.0230, 0.0242, 0.0214, 0.0230},
      {0.5 * full, 3.514, 3.6710302e-4, 0.0227858254, 0.0239858254, 0.0213782313, 0.022450556},
      {0.0, 3.428, 7.5262544e-4, 0.0225706561, 0.0237706561, 0.0213564625, 0.021901111},
  };
  for (const Row& r : rows) {
    INFO("propellant " << r.propellant << " kg");
    const MassProperties mp = mass_properties(v, r.propellant);
    REQUIRE(mp.mass == Approx(r.mass).epsilon(1e-12));
    REQUIRE(mp.center_of_mass.x() == Approx(0.0).margin(1e-15));
    REQUIRE(mp.center_of_mass.y() == Approx(0.0).margin(1e-15));
    REQUIRE(mp.center_of_mass.z() == Approx(r.com_z).margin(1e-11));
    REQUIRE(mp.inertia(0, 0) == Approx(r.ixx).epsilon(1e-8));
    REQUIRE(mp.inertia(1, 1) == Approx(r.iyy).epsilon(1e-8));
    REQUIRE(mp.inertia(2, 2) == Approx(r.izz).epsilon(1e-8));
    REQUIRE((mp.inertia - Mat3(mp.inertia.diagonal().asDiagonal())).cwiseAbs().maxCoeff() < 1e-15);
    // Not the old uniform scaling J (m / m_wet): 1.6–3 % apart in Ixx once propellant has left.
    if (r.propellant < full) REQUIRE(std::fabs(mp.inertia(0, 0) - r.old_ixx) > 0.01 * r.ixx);
  }

  // A general case: off-axis, tilted tank and an off-centre, full-tensor vehicle, against the
  // route through the geometric centre with the cylinder integrated numerically.
  VehicleModel g = v;
  g.center_of_mass = Vec3(0.002, -0.001, 0.003);
  g.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;
  g.propellant.tank.center = Vec3(0.01, -0.02, -0.01);
  g.propellant.tank.axis = Vec3(0.3, -0.2, 0.9).normalized();
  for (double m : {full, 0.5 * full, 0.0}) {
    INFO("general tank, propellant " << m << " kg");
    const MassProperties mp = mass_properties(g, m);
    const Expected e = by_hand(g, m);
    REQUIRE(mp.mass == Approx(e.mass).epsilon(1e-12));
    REQUIRE((mp.center_of_mass - e.com).norm() < 1e-12);
    // Quadrature error of the cylinder (~1e-3 of its ~2 % share) bounds the agreement.
    REQUIRE((mp.inertia - e.inertia).cwiseAbs().maxCoeff() < 2e-7);
    // Exactly symmetric, bit for bit (ODE and the free-flight integrator take it as a symmetric tensor).
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) REQUIRE(mp.inertia(i, j) == mp.inertia(j, i));
  }
  // The full tank gives back the vehicle file's values exactly (rounding aside).
  const MassProperties wet = mass_properties(g, full);
  REQUIRE((wet.inertia - g.inertia).cwiseAbs().maxCoeff() < 1e-15);
  REQUIRE((wet.center_of_mass - g.center_of_mass).norm() < 1e-15);
}

TEST_CASE("the tank key: it must fit in the shell and leave a physical dry vehicle", "[plant][propellant]") {
  const std::string flight = test::read_text(kFlight);
  const std::string tank = "tank: {center: [0.0, 0.0, -0.015], axis: [0, 0, 1], radius: 0.0225, length: 0.160}";
  {
    test::TempFile f("tank_outside.yaml", replace(flight, tank, "tank: {center: [0.0, 0.0, -0.05], axis: [0, 0, 1], radius: 0.0225, length: 0.160}"));
    const auto e = test::expect_config_error([&] { load_vehicle(f.path()); });
    REQUIRE(e.key_path() == "propellant.tank");
    REQUIRE_THAT(e.message(), Catch::Contains("does not fit inside the shell"));
  }
  {
    test::TempFile f("tank_axis.yaml", replace(flight, tank, "tank: {center: [0.0, 0.0, -0.015], axis: [0, 0, 2], radius: 0.0225, length: 0.160}"));
    REQUIRE(test::expect_config_error([&] { load_vehicle(f.path()); }).key_path() == "propellant.tank.axis");
  }
  {
    test::TempFile f("tank_missing.yaml", replace(flight, tank, ""));
    REQUIRE_THAT(test::expect_config_error([&] { load_vehicle(f.path()); }).message(), Catch::Contains("tank"));
  }
  {  // a vehicle lighter in inertia than its own full propellant cylinder (4.2e-4 kg m² about x)
    std::string heavy = replace(flight, "inertia: [[0.0230, 0.0, 0.0], [0.0, 0.0242, 0.0], [0.0, 0.0, 0.0214]]",
                                "inertia: [[0.0003, 0.0, 0.0], [0.0, 0.0003, 0.0], [0.0, 0.0, 0.0003]]");
    test::TempFile f("tank_heavy.yaml", heavy);
    const auto e = test::expect_config_error([&] { load_vehicle(f.path()); });
    REQUIRE(e.key_path() == "propellant.tank");
    REQUIRE_THAT(e.message(), Catch::Contains("would not be physical"));
  }
}

TEST_CASE("burning half the tank moves the centre of mass, not the geometric centre, a pure torque then "
          "spins the sphere per the new inertia",
          "[plant][propellant]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  const auto& v = sc.spheres[0].vehicle;
  plant::Plant p(sc);
  hal::Hardware& hw = p.hardware(1);
  // All twelve thrusters: opposed pairs cancel exactly (no scatter), the tank empties.
  hw.set_valves({0, 0x0FFF});
  const double half = 0.5 * v.propellant.initial_mass;
  while (p.thrusters(1).propellant_remaining() > half) p.step();
  hw.set_valves({p.tick(), 0});
  p.run_until(p.time() + 0.1);
  const auto& tb = p.thrusters(1);
  const double left = tb.propellant_remaining();
  INFO("burned to " << left << " kg in " << p.time() << " s");
  REQUIRE(left == Approx(half).epsilon(0.01));

  const MassProperties mp = tb.mass_properties();
  const Expected e = by_hand(v, left);
  REQUIRE(mp.mass == Approx(e.mass).epsilon(1e-12));
  REQUIRE((mp.center_of_mass - e.com).norm() < 1e-12);
  REQUIRE((mp.inertia - e.inertia).cwiseAbs().maxCoeff() < 2e-7);
  REQUIRE(mp.center_of_mass.z() == Approx(3.67e-4).epsilon(0.02));  // moved up, away from the tank

  // The world follows (to within its 0.1 g refresh) and the truth is the geometric centre's: the
  // sphere has not moved although ODE's body (its centre of mass) moved 0.37 mm.
  const plant::BodyState& b = p.truth(1);
  REQUIRE((b.center_of_mass - mp.center_of_mass).norm() < 1e-6);
  REQUIRE((b.position - sc.spheres[0].initial.position).norm() < 1e-12);
  REQUIRE(b.velocity.norm() < 1e-12);
  REQUIRE(b.rate.norm() < 1e-12);

  // Thrusters 5 and 12: a pure +x couple 2 φ (9.7 cm) (Table 2.3), 200 ms. The couple's torque does
  // not depend on where the centre of mass is; the spin-up does depend on the inertia.
  const hal::Millis t0 = p.tick();
  hw.set_valves({t0, static_cast<std::uint16_t>((1U << 4) | (1U << 11))});
  hw.set_valves({t0 + 200, 0});
  p.run_until(p.time() + 0.3);
  const double angular_impulse = 2 * v.thrust * 0.097 * (0.2 - v.solenoid_delay + 0.5 * sc.spheres[0].hardware.valve_fall_time);
  const double ixx_new = p.thrusters(1).inertia()(0, 0);
  const double ixx_old = v.inertia(0, 0) * p.thrusters(1).mass() / v.mass;  // uniform-density scaling
  INFO("ω_x " << p.truth(1).rate.x() << " rad/s; tank model " << angular_impulse / ixx_new << ", old scaling "
              << angular_impulse / ixx_old << ", full-tank inertia " << angular_impulse / v.inertia(0, 0));
  REQUIRE(p.truth(1).rate.x() == Approx(angular_impulse / ixx_new).epsilon(2e-4));
  REQUIRE(std::fabs(angular_impulse / ixx_new - angular_impulse / ixx_old) > 0.01 * angular_impulse / ixx_new);
  REQUIRE(std::hypot(p.truth(1).rate.y(), p.truth(1).rate.z()) < 1e-9);
  // A pure couple about a centre of mass 0.37 mm above the geometric centre: the centre of mass
  // stays at rest, the geometric centre circles it, v = ω × (−R c) (≈ 6e-5 m/s). A mass refresh
  // during the spin-up moves the centre of mass to a neighbouring material point, which moves at
  // ω × (≤ 0.5 µm): hence the tolerance.
  const Vec3 w_global = theta(p.truth(1).attitude).transpose() * p.truth(1).rate;
  const Vec3 arm = -(theta(p.truth(1).attitude).transpose() * p.truth(1).center_of_mass);
  INFO("geometric centre velocity " << p.truth(1).velocity.transpose() << ", ω × (−R c) " << w_global.cross(arm).transpose());
  REQUIRE(w_global.cross(arm).norm() > 5e-5);
  REQUIRE((p.truth(1).velocity - w_global.cross(arm)).norm() < 1e-7);
}

TEST_CASE("the plant's step allocates nothing while thrusters pulse and the IMU averages", "[plant][propellant][imu]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  plant::Plant p(sc);
  struct Sink : hal::HardwareListener {
    double sum = 0.0;
    void on_imu(const hal::ImuSample& s) override { sum += s.accel[0]; }
    void on_ir(const hal::IrEvent&) override {}
    void on_tof(const hal::TofFrame&) override {}
    void on_radio(const hal::RadioPacket&) override {}
  } sink;
  p.hardware(1).set_listener(&sink);
  p.run_until(0.05);
  test::AllocGuard guard;
  for (int k = 0; k < 20; ++k) {  // 2 s: 200 IMU samples, 20 pulses, several mass refreshes
    const hal::Millis t = p.tick();
    p.hardware(1).set_valves({t, 0x0FFF});
    p.hardware(1).set_valves({t + 60, 0});
    for (int i = 0; i < 100; ++i) p.step();
  }
  REQUIRE(guard.allocations() == 0);
  REQUIRE(p.thrusters(1).propellant_used() > 3e-4);
}

TEST_CASE("a replaced tank is full: no propellant used, the full tank's mass properties, and a dry sphere thrusts again",
          "[plant][propellant]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  const auto& v = sc.spheres[0].vehicle;
  plant::Plant p(sc);
  hal::Hardware& hw = p.hardware(1);
  hw.set_valves({0, 0x0FFF});  // every thruster, opposed pairs cancelling, until the tank is dry
  while (p.thrusters(1).empty_at() < 0.0) p.step();
  p.run_until(p.time() + 0.1);
  REQUIRE(p.thrusters(1).propellant_remaining() <= 0.0);
  const double dry_mass = p.thrusters(1).mass();
  REQUIRE(dry_mass == Approx(v.mass - v.propellant.initial_mass).epsilon(1e-12));
  const Vec3 at = p.truth(1).position;
  p.replace_tank(1);
  const auto& tb = p.thrusters(1);
  CHECK(tb.propellant_used() == 0.0);
  CHECK(tb.empty_at() < 0.0);
  // The full tank's figures are the vehicle file's (hand figures: by_hand at the initial mass).
  const Expected e = by_hand(v, v.propellant.initial_mass);
  CHECK(tb.mass() == Approx(e.mass).epsilon(1e-12));
  CHECK(tb.mass() == Approx(v.mass).epsilon(1e-12));
  CHECK((tb.center_of_mass() - e.com).norm() < 1e-12);
  // The world has the new centre of mass at once, and the sphere did not move (the truth is the
  // geometric centre's).
  CHECK((p.truth(1).center_of_mass - e.com).norm() < 1e-12);
  CHECK((p.truth(1).position - at).norm() < 1e-12);
  // The valves still commanded open push again: one opposed pair is cut, so the others give a
  // net force and the propellant flows.
  hw.set_valves({p.tick(), static_cast<std::uint16_t>(0x0FFF & ~(1U << 0))});  // thruster 1 off: 7 pushes alone
  p.run_until(p.time() + 0.2);
  CHECK(p.thrusters(1).propellant_used() > 0.0);
  CHECK(p.truth(1).velocity.norm() > 1e-4);
}
