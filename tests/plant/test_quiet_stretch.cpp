// Quiet stretches of the world (world.hpp): free flight with no force or torque integrated once
// per stretch and read in between. Checked against the step-by-step integration of the same world
// (plan_quiet(…, false)), against a fine quadrature of the step integrator for the IMU's integrals,
// and for what must not change: reading the truth (or not) never moves the trajectory, and a body
// coasting into a wall meets it at the same step.
#include <cmath>

#include <catch2/catch.hpp>

#include "plant_fixtures.hpp"
#include "spheres/plant/free_flight.hpp"
#include "spheres/plant/world.hpp"

using namespace spheres;
using plant::World;

namespace {

// A tumble with a full inertia tensor from a tilted attitude.
plant::PlantScenario tumbling() {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.vehicle.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;
  s.initial.rate = Vec3(0.2, -0.1, 0.15);
  s.initial.attitude = normalized(Quaternion(0.3, -0.1, 0.2, 0.9));
  return sc;
}

// One sphere at rest, not turning, its centre of mass at the geometric centre (which then moves in
// a straight line under a force through it).
plant::PlantScenario still_sphere() {
  auto sc = test::scenario("plant_one_sphere.yaml");
  sc.spheres[0].vehicle.center_of_mass = Vec3::Zero();
  sc.spheres[0].initial.rate = Vec3::Zero();
  return sc;
}

// ODE makes the contact at the step the shells overlap (a plane's at once, a sphere's from the step
// after): within 2.5 steps after the touch, never before it.
void check_first_contact(int first, double t_touch) {
  REQUIRE(first > 0);
  CHECK(first >= t_touch * 1000.0 - 0.5);
  CHECK(first <= t_touch * 1000.0 + 2.5);
}

}  // namespace

TEST_CASE("quiet stretches follow the step-by-step integration, also when a force or a new mass ends one early",
          "[plant][world][quiet]") {
  auto sc = tumbling();
  auto& s = sc.spheres[0];
  World quiet(sc.testbed, sc.spheres), stepwise(sc.testbed, sc.spheres);
  double worst_pos = 0.0, worst_rate = 0.0, worst_angle = 0.0;
  int quiet_steps = 0;
  for (int k = 0; k < 3000; ++k) {
    stepwise.plan_quiet(0, false, 0);  // every step integrated alone
    for (World* w : {&quiet, &stepwise}) {
      if (k % 97 == 43 || k % 97 == 44) w->add_body_force(0, Vec3(0.1, 0.0, 0.0), Vec3(0.0, 0.0965, 0.0));
      if (k == 1234) w->set_mass_properties(0, 4.1, 1.02 * s.vehicle.inertia);
      w->step(0.001);
    }
    if (quiet.stepped_quietly(0)) ++quiet_steps;
    REQUIRE_FALSE(stepwise.stepped_quietly(0));
    const plant::BodyState &a = quiet.state(0), &b = stepwise.state(0);
    worst_pos = std::max(worst_pos, (a.position - b.position).norm());
    worst_rate = std::max(worst_rate, (a.rate - b.rate).norm());
    worst_angle = std::max(worst_angle, rotation_angle(attitude_error(a.attitude, b.attitude)));
  }
  INFO("quiet steps " << quiet_steps << ", worst |Δr| " << worst_pos << " m, |Δω| " << worst_rate << " rad/s, angle "
                      << worst_angle << " rad");
  CHECK(quiet_steps > 2500);  // most steps were quiet: pulses every 97 steps end a stretch early
  CHECK(worst_pos < 1e-12);
  CHECK(worst_rate < 1e-12);
  CHECK(worst_angle < 1e-12);
  CHECK(std::fabs(quiet.state(0).rate.x() - s.initial.rate.x()) > 0.01);  // the pulses changed the motion
}

TEST_CASE("a new inertia at any phase of the stretches: the next stretch starts from the rates it gives",
          "[plant][world][quiet]") {
  // A stretch starts from the end rates of the one before it (ω̇ = J⁻¹(−ω × Jω) among them) only
  // while they are the rates of the body as it is. A mass update that falls on a stretch's planned
  // end leaves no stretch to end, yet changes J: the next stretch must not start from the old ω̇.
  // Ten updates put one at every phase of the 10-step stretches.
  auto sc = tumbling();
  // Not a multiple of the old tensor: ω̇ = J⁻¹(−ω × Jω) is the same for J and c·J.
  const Mat3 inertia = sc.spheres[0].vehicle.inertia + Vec3(0.004, 0.0, -0.003).asDiagonal().toDenseMatrix();
  for (int phase = 0; phase < 10; ++phase) {
    World quiet(sc.testbed, sc.spheres), stepwise(sc.testbed, sc.spheres);
    double worst_rate = 0.0, worst_angle = 0.0;
    for (int k = 0; k < 400; ++k) {
      stepwise.plan_quiet(0, false, 0);
      for (World* w : {&quiet, &stepwise}) {
        if (k == 200 + phase) w->set_mass_properties(0, 4.0, inertia);
        w->step(0.001);
      }
      const plant::BodyState &a = quiet.state(0), &b = stepwise.state(0);
      worst_rate = std::max(worst_rate, (a.rate - b.rate).norm());
      worst_angle = std::max(worst_angle, rotation_angle(attitude_error(a.attitude, b.attitude)));
    }
    INFO("phase " << phase << ": worst |Δω| " << worst_rate << " rad/s, angle " << worst_angle << " rad");
    // (Starting from the old inertia's end rates, the phase that put the update on a planned end
    // was 1.9e-5 rad/s and 3.0e-6 rad off; the others ~4e-16 and 1e-14.)
    CHECK(worst_rate < 1e-12);
    CHECK(worst_angle < 1e-12);
  }
}

TEST_CASE("powered stretches follow the step-by-step integration, also when a new wrench, a mass or an unplanned "
          "end cuts one short", "[plant][world][quiet][powered]") {
  auto sc = tumbling();
  auto& s = sc.spheres[0];
  World powered(sc.testbed, sc.spheres), stepwise(sc.testbed, sc.spheres);
  double worst_pos = 0.0, worst_vel = 0.0, worst_rate = 0.0, worst_angle = 0.0;
  int stretched = 0, in_pulse = 0;
  for (int k = 0; k < 3000; ++k) {
    // Every 100 steps: a pulse of 40 steps (wrench A), then 17 of wrench B, then nothing. The plan
    // says each wrench lasts 9 steps more than it does (a command the plant did not know of), and
    // the mass changes inside a pulse.
    const int phase = k % 100;
    const bool a = phase >= 10 && phase < 50, b = phase >= 50 && phase < 67;
    stepwise.plan_quiet(0, false, 0);
    powered.plan_powered(0, k + 9);
    for (World* w : {&powered, &stepwise}) {
      if (a) w->add_body_force(0, Vec3(0.098, 0.0, 0.02), Vec3(0.0, 0.0965, 0.0));
      if (b) w->add_body_wrench(0, Vec3(0.0, -0.05, 0.0), Vec3(0.004, 0.0, -0.002));
      if (k == 1234) w->set_mass_properties(0, 4.1, 1.02 * s.vehicle.inertia);
      w->step(0.001);
    }
    if (a || b) ++in_pulse;
    if ((a || b) && powered.stepped_quietly(0)) ++stretched;
    REQUIRE_FALSE(stepwise.stepped_quietly(0));
    const plant::BodyState &p = powered.state(0), &q = stepwise.state(0);
    worst_pos = std::max(worst_pos, (p.position - q.position).norm());
    worst_vel = std::max(worst_vel, (p.velocity - q.velocity).norm());
    worst_rate = std::max(worst_rate, (p.rate - q.rate).norm());
    worst_angle = std::max(worst_angle, rotation_angle(attitude_error(p.attitude, q.attitude)));
  }
  INFO("stretched pulse steps " << stretched << " of " << in_pulse << ", worst |Δr| " << worst_pos << " m, |Δv| "
                                << worst_vel << " m/s, |Δω| " << worst_rate << " rad/s, angle " << worst_angle << " rad");
  CHECK(stretched > in_pulse * 3 / 4);
  // One fourth-order step over a stretch (up to 10 ms) against ten of 1 ms: RK4's own error, which
  // the torque's rate change adds to. Measured: 4e-13 m, 4e-13 m/s, 3e-13 rad/s, 5e-12 rad.
  CHECK(worst_pos < 1e-12);
  CHECK(worst_vel < 1e-12);
  CHECK(worst_rate < 1e-12);
  CHECK(worst_angle < 1e-11);
  CHECK((stepwise.state(0).velocity - s.initial.velocity).norm() > 0.01);  // the pulses changed the motion
}

TEST_CASE("a quiet stretch's integrals of ω and ωωᵀ are those of a fine quadrature", "[plant][world][quiet]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.vehicle.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;
  s.initial.rate = Vec3(0.6, -0.3, 0.4);  // fast, so that ω and ωωᵀ change visibly over the stretch
  World world(sc.testbed, sc.spheres);
  world.plan_quiet(0, true, 7);  // the stretch must end by step 7
  plant::QuietStretch q;
  int k = 0;
  while (!world.take_quiet(0, q)) {
    world.step(0.001);
    ++k;
  }
  REQUIRE(k == 7);
  REQUIRE(q.steps == 7);
  REQUIRE(q.seconds == Approx(0.007).margin(1e-15));
  // The same 7 ms by the composite Simpson rule over 7000 substeps of the step integrator.
  plant::FreeBody b;
  b.q = Eigen::Quaterniond::Identity();  // the scenario's initial attitude is the identity, at the centre of mass
  b.omega_body = s.initial.rate;
  const Mat3 J = s.vehicle.inertia, J_inv = J.inverse();
  const int n = 7000;
  const double h = 0.007 / n;
  Vec3 wi = Vec3::Zero();
  Mat3 wwi = Mat3::Zero();
  for (int i = 0; i <= n; ++i) {
    const double c = (i == 0 || i == n) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    wi += c * b.omega_body;
    wwi += c * b.omega_body * b.omega_body.transpose();
    if (i < n) plant::free_flight_step(b, 1.0, J, J_inv, Vec3::Zero(), Vec3::Zero(), h);
  }
  wi *= h / 3.0;
  wwi *= h / 3.0;
  INFO("∫ω " << q.rate_integral.transpose() << " vs " << wi.transpose());
  CHECK((q.rate_integral - wi).norm() < 1e-14);
  CHECK((q.rate_outer_integral - wwi).norm() < 1e-14);
  CHECK((q.rate_change - (b.omega_body - s.initial.rate)).norm() < 1e-13);
  CHECK((q.end_rate - b.omega_body).norm() < 1e-13);
  CHECK(q.rate_change.norm() > 1e-5);  // ω did change over the stretch: the integrals are not those of a constant
}

TEST_CASE("reading the truth inside quiet stretches never moves the trajectory: same bytes read or not", "[plant][world][quiet]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.initial.rate = Vec3(0.2, -0.1, 0.15);
  s.initial.velocity = Vec3(0.01, 0.0, -0.005);
  World every(sc.testbed, sc.spheres), seldom(sc.testbed, sc.spheres);
  int compared = 0;
  for (int k = 1; k <= 2000; ++k) {
    for (World* w : {&every, &seldom}) {
      if (k % 61 == 5) w->add_body_force(0, Vec3(0.05, 0.0, 0.0), Vec3(0.0, 0.0965, 0.0));
      w->step(0.001);
    }
    const plant::BodyState& a = every.state(0);  // every step: most are read from a span
    if (k % 37 != 0) continue;
    const plant::BodyState& b = seldom.state(0);
    ++compared;
    REQUIRE(a.position == b.position);
    REQUIRE(a.velocity == b.velocity);
    REQUIRE(a.attitude.v == b.attitude.v);
    REQUIRE(a.rate == b.rate);
    REQUIRE(a.angular_acceleration == b.angular_acceleration);
  }
  REQUIRE(compared == 54);
}

TEST_CASE("a body coasting into a wall inside quiet stretches meets it at the step the step-by-step world does", "[plant][world][quiet]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.initial.rate = Vec3(0.0, 0.1, 0.3);
  s.initial.velocity = Vec3(0.0437, 0.0, 0.0);  // towards the +x wall (touching it mid-step, not at a step's end)
  World quiet(sc.testbed, sc.spheres), stepwise(sc.testbed, sc.spheres);
  const double x_wall = sc.testbed.volume_max.x(), r = 0.5 * s.vehicle.shell_diameter;
  const int steps = static_cast<int>((x_wall - r - s.initial.position.x()) / 0.0437 * 1000.0) + 3000;  // meets it, bounces
  double worst_pos = 0.0, worst_rate = 0.0, worst_wdot = 0.0;
  int quiet_steps = 0;
  for (int k = 0; k < steps; ++k) {
    stepwise.plan_quiet(0, false, 0);
    quiet.step(0.001);
    stepwise.step(0.001);
    if (quiet.stepped_quietly(0)) ++quiet_steps;
    if (k % 50 != 0 && std::fabs(stepwise.state(0).position.x() - (x_wall - r)) > 0.005) continue;  // read near the wall
    INFO("step " << k << ": x " << quiet.state(0).position.x() << " (quiet) vs " << stepwise.state(0).position.x()
                  << " (step by step), in a stretch: " << quiet.in_quiet_stretch(0));
    REQUIRE(quiet.contacts() == stepwise.contacts());
    const plant::BodyState &a = quiet.state(0), &b = stepwise.state(0);
    worst_pos = std::max(worst_pos, (a.position - b.position).norm());
    worst_rate = std::max(worst_rate, (a.rate - b.rate).norm());
    worst_wdot = std::max(worst_wdot, (a.angular_acceleration - b.angular_acceleration).norm());
  }
  INFO("quiet steps " << quiet_steps << " of " << steps << ", contacts " << quiet.contacts() << ", worst |Δr| " << worst_pos
                      << " m, |Δω| " << worst_rate << " rad/s, |Δω̇| " << worst_wdot << " rad/s²");
  CHECK(quiet.contacts() > 0);                          // it did touch the wall
  CHECK(quiet.state(0).velocity.x() < 0.0);             // and came back
  CHECK(quiet_steps > steps / 2);                       // coasting in stretches on the way
  CHECK(worst_pos < 1e-9);
  CHECK(worst_rate < 1e-9);
  CHECK(worst_wdot < 1e-8);  // a difference of rates 1e-13 apart over 1 ms
}

TEST_CASE("after a bounce the stretches start from the rates of the state ODE gives back", "[plant][world][quiet]") {
  // The body is handed to ODE near the wall and taken back after the bounce; its next stretch must
  // start from the new state's rates. A stretch that ended at its planned end just before the
  // hand-over once left its end rates marked current, and the stretch after the bounce started
  // from those: every state read inside it was off. Ten starting points put the hand-over at
  // every phase of the 10-step stretches; after the first contact every step is read.
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.initial.rate = Vec3(0.0, 0.1, 0.3);
  s.initial.velocity = Vec3(0.05, 0.0, 0.0);
  const double x_wall = sc.testbed.volume_max.x(), r = 0.5 * s.vehicle.shell_diameter;
  double worst_angle = 0.0, worst_rate = 0.0;
  for (int phase = 0; phase < 10; ++phase) {
    s.initial.position.x() = x_wall - r - 0.01 - 0.00005 * phase;  // one step of travel further each time
    World quiet(sc.testbed, sc.spheres), stepwise(sc.testbed, sc.spheres);
    for (int k = 0; k < 1200; ++k) {
      stepwise.plan_quiet(0, false, 0);
      quiet.step(0.001);
      stepwise.step(0.001);
      if (stepwise.contacts() == 0) continue;
      const plant::BodyState &a = quiet.state(0), &b = stepwise.state(0);
      worst_rate = std::max(worst_rate, (a.rate - b.rate).norm());
      worst_angle = std::max(worst_angle, rotation_angle(attitude_error(a.attitude, b.attitude)));
    }
    REQUIRE(quiet.contacts() > 0);
    REQUIRE(quiet.state(0).velocity.x() < 0.0);  // it bounced
  }
  // (With the stale rates: 9.7e-8 rad/s and 2.9e-6 rad. ODE's contact steps carry the two worlds'
  // 1e-13 differences before the bounce to ~2e-9 after it.)
  INFO("worst |Δω| " << worst_rate << " rad/s, angle " << worst_angle << " rad");
  CHECK(worst_rate < 1e-8);
  CHECK(worst_angle < 1e-8);
}

// Contact windows (world.cpp): a free body with no force is tested against the walls and the other
// spheres only when its window ends. A window too long would let a body fly into a wall or another
// sphere unseen; the first contact must come at the step the straight-line motion predicts.
TEST_CASE("contact windows never let a coasting body meet a wall or another sphere late", "[plant][world][quiet]") {
  SECTION("a wall") {
    auto sc = test::scenario("plant_one_sphere.yaml");
    auto& s = sc.spheres[0];
    s.vehicle.center_of_mass = Vec3::Zero();  // the centre moves in a straight line
    s.initial.rate = Vec3(0.0, 0.1, 0.3);
    s.initial.velocity = Vec3(0.0, -0.0371, 0.0);  // towards the y = 0 wall
    World world(sc.testbed, sc.spheres);
    const double r = 0.5 * s.vehicle.shell_diameter;
    const double t_touch = (s.initial.position.y() - sc.testbed.volume_min.y() - r) / 0.0371;
    int first = -1;
    for (int k = 1; k <= static_cast<int>(t_touch * 1000.0) + 500 && first < 0; ++k) {
      world.step(0.001);
      if (world.contacts() > 0) first = k;
      if (first < 0 && k < static_cast<int>(t_touch * 1000.0) - 100) {
        REQUIRE(world.state(0).position.y() - r > 0.0);  // never through the wall before
      }
    }
    INFO("first contact at step " << first << ", touch predicted at " << t_touch * 1000.0 << " ms");
    check_first_contact(first, t_touch);
  }
  SECTION("a wall, after a pulse flown in powered stretches") {
    // 400 ms of 0.2 N along −y through the centre of mass (no torque, no rate: a straight line),
    // planned as the plant plans a pulse, then coasting into the y = 0 wall. A window opened with
    // a powered stretch's start velocity instead of the step's would let it meet the wall late.
    const auto sc = still_sphere();
    const auto& s = sc.spheres[0];
    World world(sc.testbed, sc.spheres);
    const double r = 0.5 * s.vehicle.shell_diameter, F = 0.2, t_p = 0.4, m = s.vehicle.mass;
    const double v = F * t_p / m, during = 0.5 * F / m * t_p * t_p;
    const double t_touch = t_p + (s.initial.position.y() - sc.testbed.volume_min.y() - r - during) / v;
    int first = -1, stretched = 0;
    for (int k = 0; k <= static_cast<int>(t_touch * 1000.0) + 500 && first < 0; ++k) {
      if (k < 400) {
        world.plan_powered(0, 400);
        world.add_body_force(0, Vec3(0.0, -F, 0.0), Vec3::Zero());
      }
      world.step(0.001);
      if (k < 400 && world.stepped_quietly(0)) ++stretched;
      if (world.contacts() > 0) first = k + 1;
    }
    INFO("first contact at step " << first << ", touch predicted at " << t_touch * 1000.0 << " ms; " << stretched
                                  << " of the pulse's 400 steps in powered stretches");
    REQUIRE(stretched > 350);
    check_first_contact(first, t_touch);
  }
  SECTION("a wall, under thrust all the way (windows that count on the thrust's acceleration)") {
    // 0.05 N along −y through the centre of mass from rest, every step, planned as the plant plans
    // a pulse: y(t) = y0 − ½ (F/m) t². The windows opened under it must assume that acceleration.
    const auto sc = still_sphere();
    const auto& s = sc.spheres[0];
    World world(sc.testbed, sc.spheres);
    const double r = 0.5 * s.vehicle.shell_diameter, F = 0.05, a = F / s.vehicle.mass;
    const double t_touch = std::sqrt(2.0 * (s.initial.position.y() - sc.testbed.volume_min.y() - r) / a);
    int first = -1, clear = 0;
    for (int k = 0; k <= static_cast<int>(t_touch * 1000.0) + 500 && first < 0; ++k) {
      world.plan_powered(0, k + 10);
      world.add_body_force(0, Vec3(0.0, -F, 0.0), Vec3::Zero());
      world.step(0.001);
      if (world.clear_of_walls(0)) ++clear;
      if (world.contacts() > 0) first = k + 1;
    }
    INFO("first contact at step " << first << ", touch predicted at " << t_touch * 1000.0 << " ms; "
                                  << clear << " steps inside a wall window");
    REQUIRE(clear > 0.5 * t_touch * 1000.0);  // the windows did open under the thrust
    check_first_contact(first, t_touch);
  }
  SECTION("another sphere, both under thrust towards each other") {
    auto sc = test::scenario("plant_three_spheres.yaml");
    sc.spheres.pop_back();  // spheres 1 and 2, 0.6 m apart along x
    for (auto& s : sc.spheres) {
      s.vehicle.center_of_mass = Vec3::Zero();
      s.initial.rate = Vec3::Zero();
      s.initial.velocity = Vec3::Zero();
      s.initial.attitude = Quaternion::identity();  // body x along global x: the forces along the line
    }
    World world(sc.testbed, sc.spheres);
    const double F0 = 0.03, F1 = 0.02;
    const double gap = sc.spheres[1].initial.position.x() - sc.spheres[0].initial.position.x() -
                       0.5 * (sc.spheres[0].vehicle.shell_diameter + sc.spheres[1].vehicle.shell_diameter);
    const double t_touch = std::sqrt(2.0 * gap / (F0 / sc.spheres[0].vehicle.mass + F1 / sc.spheres[1].vehicle.mass));
    int first = -1;
    for (int k = 0; k <= static_cast<int>(t_touch * 1000.0) + 500 && first < 0; ++k) {
      world.plan_powered(0, k + 10);
      world.plan_powered(1, k + 10);
      world.add_body_force(0, Vec3(F0, 0.0, 0.0), Vec3::Zero());
      world.add_body_force(1, Vec3(-F1, 0.0, 0.0), Vec3::Zero());
      world.step(0.001);
      if (world.contacts() > 0) first = k + 1;
    }
    INFO("first contact at step " << first << ", touch predicted at " << t_touch * 1000.0 << " ms");
    check_first_contact(first, t_touch);
  }
  SECTION("another sphere") {
    auto sc = test::scenario("plant_three_spheres.yaml");
    sc.spheres.pop_back();  // spheres 1 and 2, 0.6 m apart along x
    for (auto& s : sc.spheres) s.vehicle.center_of_mass = Vec3::Zero();
    sc.spheres[0].initial.velocity = Vec3(0.0214, 0.0, 0.0);
    sc.spheres[1].initial.velocity = Vec3(-0.0177, 0.0, 0.0);
    sc.spheres[1].initial.rate = Vec3(0.05, 0.0, 0.2);
    World world(sc.testbed, sc.spheres);
    const double gap = sc.spheres[1].initial.position.x() - sc.spheres[0].initial.position.x() -
                       0.5 * (sc.spheres[0].vehicle.shell_diameter + sc.spheres[1].vehicle.shell_diameter);
    const double t_touch = gap / (0.0214 + 0.0177);
    int first = -1;
    for (int k = 1; k <= static_cast<int>(t_touch * 1000.0) + 500 && first < 0; ++k) {
      world.step(0.001);
      if (world.contacts() > 0) first = k;
      if (k == 5000) {  // far from every wall, coasting: inside their wall windows (no test runs)
        CHECK(world.clear_of_walls(0));
        CHECK(world.clear_of_walls(1));
      }
    }
    INFO("first contact at step " << first << ", touch predicted at " << t_touch * 1000.0 << " ms");
    check_first_contact(first, t_touch);
    CHECK_FALSE(world.clear_of_walls(0));  // in ODE, touching: no window
  }
}
