// Rigid-body dynamics of the plant against independent references: Euler's equations integrated
// separately, conservation laws, the frame conventions, contact, and the planar lab table.
#include <array>
#include <cmath>

#include <catch2/catch.hpp>

#include "plant_fixtures.hpp"
#include "spheres/plant/world.hpp"

using namespace spheres;
using plant::World;

namespace {

// Torque-free rigid body in body coordinates: I ω̇ = −ω × Iω (Euler), q̇ = ½ Ω(ω) q (A.27).
struct Rk4Body {
  Mat3 I, I_inv;
  Vec3 w;
  Quaternion q;
  void step(double h) {
    auto f = [this](const Vec3& wv) -> Vec3 { return I_inv * (-wv.cross(I * wv)); };
    auto g = [](const Vec3& wv, const Vec4& qv) -> Vec4 { return 0.5 * omega_matrix(wv) * qv; };
    const Vec3 k1w = f(w);
    const Vec4 k1q = g(w, q.v);
    const Vec3 k2w = f(w + 0.5 * h * k1w);
    const Vec4 k2q = g(w + 0.5 * h * k1w, q.v + 0.5 * h * k1q);
    const Vec3 k3w = f(w + 0.5 * h * k2w);
    const Vec4 k3q = g(w + 0.5 * h * k2w, q.v + 0.5 * h * k2q);
    const Vec3 k4w = f(w + h * k3w);
    const Vec4 k4q = g(w + h * k3w, q.v + h * k3q);
    w += h / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w);
    q = normalized(Quaternion(q.v + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)));
  }
};

}  // namespace

TEST_CASE("torque-free asymmetric body follows Euler's equations and conserves H and T", "[plant][world]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.vehicle.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;  // full tensor
  s.initial.rate = Vec3(0.4, -0.15, 0.3);  // not about a principal axis: the body tumbles
  s.initial.attitude = normalized(Quaternion(0.1, -0.2, 0.3, 0.9));
  World world(sc.testbed, sc.spheres);

  Rk4Body ref{s.vehicle.inertia, s.vehicle.inertia.inverse(), s.initial.rate, s.initial.attitude};
  const Mat3& I = s.vehicle.inertia;
  const Vec3 h0 = theta(s.initial.attitude).transpose() * (I * s.initial.rate);  // global angular momentum
  const double t0 = 0.5 * s.initial.rate.dot(I * s.initial.rate);
  double worst_rate = 0.0, worst_angle = 0.0, worst_h = 0.0, worst_t = 0.0;
  for (int k = 0; k < 20000; ++k) {  // 20 s
    world.step(0.001);
    for (int sub = 0; sub < 10; ++sub) ref.step(0.0001);
    const plant::BodyState& b = world.state(0);
    worst_rate = std::max(worst_rate, (b.rate - ref.w).norm());
    worst_angle = std::max(worst_angle, rotation_angle(attitude_error(b.attitude, ref.q)));
    worst_h = std::max(worst_h, (theta(b.attitude).transpose() * (I * b.rate) - h0).norm() / h0.norm());
    worst_t = std::max(worst_t, std::fabs(0.5 * b.rate.dot(I * b.rate) - t0) / t0);
  }
  INFO("max |Δω| " << worst_rate << " rad/s, max attitude error " << worst_angle << " rad, |ΔH|/H " << worst_h
                   << ", |ΔT|/T " << worst_t);
  // 0.4 rad/s tumble against RK4 at a tenth of the step (test_free_flight.cpp compares with an
  // adaptive reference); ODE's first-order step was 2e-3 off here.
  CHECK(worst_rate < 1e-9);
  CHECK(worst_angle < 1e-9);
  CHECK(worst_h < 1e-10);
  CHECK(worst_t < 1e-10);
  // Free translation is exact: no force, constant velocity.
  REQUIRE((world.state(0).position - Vec3(1.0, 1.0, 1.0)).norm() < 1e-12);
}

TEST_CASE("a body-x force pushes along the body x axis as Θ(q) says", "[plant][world]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  const double th = 0.6;
  sc.spheres[0].initial.attitude = from_axis_angle(Vec3::UnitZ(), th);
  World world(sc.testbed, sc.spheres);
  const double m = sc.spheres[0].vehicle.mass;
  for (int k = 0; k < 100; ++k) {
    world.add_body_force(0, Vec3(0.2, 0.0, 0.0), Vec3::Zero());  // at the centre: no torque
    world.step(0.001);
  }
  // After 0.1 s: v = F t / m along the body x axis, which is (cos θ, sin θ, 0) in the global frame.
  const Vec3 expected = 0.2 * 0.1 / m * Vec3(std::cos(th), std::sin(th), 0.0);
  REQUIRE((world.state(0).velocity - expected).norm() < 1e-12);
  REQUIRE(world.state(0).rate.norm() < 1e-12);
  REQUIRE((world.state(0).com_acceleration - 0.2 / m * Vec3(std::cos(th), std::sin(th), 0.0)).norm() < 1e-9);
}

TEST_CASE("centre-of-mass offset: an off-axis force spins the body about the true centre", "[plant][world]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  sc.spheres[0].vehicle.center_of_mass = Vec3(0.0, 0.01, 0.0);
  World world(sc.testbed, sc.spheres);
  const Mat3 I = sc.spheres[0].vehicle.inertia;
  world.add_body_force(0, Vec3(0.1, 0.0, 0.0), Vec3::Zero());  // at the geometric centre
  world.step(0.001);
  // Torque about the centre of mass: (0 − c) × F = (0, −0.01, 0) × (0.1, 0, 0) = (0, 0, 0.001) N m.
  const Vec3 alpha = I.inverse() * Vec3(0.0, 0.0, 0.001);
  REQUIRE((world.state(0).angular_acceleration - alpha).norm() < 1e-6 * alpha.norm() + 1e-9);
}

TEST_CASE("a wrench of forces at points moves the body as Newton-Euler says, flying free and in ODE", "[plant][world]") {
  // Three forces at points (body frame, from the body origin) given to the world as one wrench
  // (their sum and their moment about the body origin): the world must shift the moment to the
  // centre of mass. The reference is the sum of (p_j − c) × F_j written out here, for a body far
  // from everything (free flight) and one 1 mm from the x = 0 wall (stepped by ODE, 2 mm rule).
  const std::array<Vec3, 3> F = {Vec3(0.11, 0.0, -0.02), Vec3(0.0, -0.13, 0.05), Vec3(0.03, 0.04, 0.12)};
  const std::array<Vec3, 3> p = {Vec3(0.0, 0.0965, 0.0), Vec3(-0.0965, 0.0, 0.0516), Vec3(0.0516, -0.0516, -0.0965)};
  const Vec3 c(0.002, -0.01, 0.004);
  Vec3 sum = Vec3::Zero(), moment = Vec3::Zero(), torque_c = Vec3::Zero();
  for (std::size_t j = 0; j < 3; ++j) {
    sum += F[j];
    moment += p[j].cross(F[j]);
    torque_c += (p[j] - c).cross(F[j]);
  }
  for (const double x : {1.0, 0.105 + 0.001}) {
    INFO("body centre at x = " << x << " m");
    auto sc = test::scenario("plant_one_sphere.yaml");
    auto& s = sc.spheres[0];
    s.vehicle.center_of_mass = c;
    s.vehicle.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;
    s.initial.position.x() = x;
    World one_wrench(sc.testbed, sc.spheres), force_by_force(sc.testbed, sc.spheres);
    one_wrench.add_body_wrench(0, sum, moment);
    for (std::size_t j = 0; j < 3; ++j) force_by_force.add_body_force(0, F[j], p[j]);
    one_wrench.step(0.001);
    force_by_force.step(0.001);
    // ω = 0 at the start; the gyroscopic term ω × Iω the step's own rate adds is about 1e-8 of α
    // (the moment left about the body origin, not shifted to c, is 23 % off here).
    const Vec3 alpha = s.vehicle.inertia.inverse() * torque_c;
    const plant::BodyState& b = one_wrench.state(0);
    CHECK((b.angular_acceleration - alpha).norm() < 1e-6 * alpha.norm());
    CHECK((b.com_acceleration - sum / s.vehicle.mass).norm() < 1e-9 * sum.norm() / s.vehicle.mass);
    CHECK((b.rate - force_by_force.state(0).rate).norm() < 1e-15);
    CHECK((b.velocity - force_by_force.state(0).velocity).norm() < 1e-15);
  }
}

TEST_CASE("walls and other spheres stop a sphere", "[plant][world]") {
  auto sc = test::scenario("plant_three_spheres.yaml");
  sc.spheres[0].initial.velocity = Vec3(-0.3, 0.0, 0.0);  // sphere 1 heads for the x = 0 wall
  sc.spheres[1].initial.velocity = Vec3(0.0, 0.0, 0.0);
  const Vec3 to_2 = (sc.spheres[1].initial.position - sc.spheres[2].initial.position).normalized();
  sc.spheres[2].initial.velocity = 0.2 * to_2;  // sphere 3 heads straight for sphere 2
  World world(sc.testbed, sc.spheres);
  const double r = 0.105;
  double min_wall = 1e9, min_gap = 1e9;
  for (int k = 0; k < 6000; ++k) {
    world.step(0.001);
    min_wall = std::min(min_wall, world.state(0).position.x() - r);
    for (int i = 0; i < 3; ++i)
      for (int j = i + 1; j < 3; ++j)
        min_gap = std::min(min_gap, (world.state(i).position - world.state(j).position).norm() - 2 * r);
  }
  INFO("deepest wall penetration " << -min_wall << " m, deepest sphere overlap " << -min_gap << " m");
  REQUIRE(world.contacts() > 0);
  REQUIRE(min_wall > -0.005);
  REQUIRE(world.state(0).velocity.x() > 0.0);  // it bounced
  REQUIRE(min_gap > -0.005);
  REQUIRE(min_gap < 0.001);  // they did touch
  // Equal masses, central impact: momentum is conserved and sphere 2 now moves away from 3.
  const Vec3 p_after = world.state(1).velocity + world.state(2).velocity;
  REQUIRE((p_after - 0.2 * to_2).norm() < 0.01 * 0.2);
  REQUIRE(world.state(1).velocity.dot(to_2) > 0.1);
}

TEST_CASE("the lab table is planar, drifts down its tilt and has residual friction", "[plant][world]") {
  auto sc = test::scenario("plant_lab.yaml");
  const auto& table = sc.testbed.table;
  World world(sc.testbed, sc.spheres);
  REQUIRE(world.gravity().z() == Approx(-9.80665));
  for (int k = 0; k < 200; ++k) {
    world.add_body_force(0, Vec3(0.0, 0.0, 0.5), Vec3(0.05, 0.0, 0.0));  // vertical push and a roll torque
    world.step(0.001);
  }
  const plant::BodyState& b = world.state(0);
  REQUIRE(b.position.z() == Approx(table.center_height).margin(1e-9));   // the carriage stays on the glass
  REQUIRE(std::hypot(b.rate.x(), b.rate.y()) < 1e-9);                    // no roll or pitch
  REQUIRE(std::hypot(b.attitude.q1(), b.attitude.q2()) < 1e-9);
  // Free drift: a = −g sin(tilt) minus friction μ g along the motion (once moving).
  const Vec3 v0 = b.velocity;
  for (int k = 0; k < 2000; ++k) world.step(0.001);
  const Vec3 a = (world.state(0).velocity - v0) / 2.0;
  const Eigen::Vector2d tilt_acc(-9.80665 * std::sin(table.tilt.x()), -9.80665 * std::sin(table.tilt.y()));
  const Eigen::Vector2d dir = tilt_acc.normalized();
  const Eigen::Vector2d expected = tilt_acc - table.friction * 9.80665 * dir;
  INFO("a = " << a.transpose() << "  expected " << expected.transpose());
  REQUIRE(a.x() == Approx(expected.x()).epsilon(0.03));
  REQUIRE(a.y() == Approx(expected.y()).epsilon(0.03));
}

TEST_CASE("a sphere with a half-empty tank responds to a pure torque per the tank model's inertia", "[plant][world][propellant]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.initial.attitude = normalized(Quaternion(0.1, -0.2, 0.3, 0.9));
  World world(sc.testbed, sc.spheres);
  const VehicleModel& v = s.vehicle;
  const MassProperties half = mass_properties(v, 0.5 * v.propellant.initial_mass);
  world.set_mass_properties(0, half.mass, half.inertia, half.center_of_mass);
  // Moving ODE's body to the new centre of mass leaves the truth (the geometric centre) alone.
  REQUIRE((world.state(0).position - s.initial.position).norm() < 1e-15);
  REQUIRE((world.state(0).center_of_mass - half.center_of_mass).norm() < 1e-18);
  REQUIRE(world.state(0).velocity.norm() < 1e-15);

  // Two couples (equal and opposite forces at ±p, body frame): torque 2 p × F, no net force.
  const Vec3 f1(0.0, 0.1, 0.05), p1(0.08, 0.0, 0.0), f2(0.07, 0.0, 0.0), p2(0.0, 0.0, 0.06);
  const Vec3 torque = 2.0 * (p1.cross(f1) + p2.cross(f2));
  world.add_body_force(0, f1, p1);
  world.add_body_force(0, -f1, -p1);
  world.add_body_force(0, f2, p2);
  world.add_body_force(0, -f2, -p2);
  world.step(0.001);
  // At rest, Euler's equations reduce to J ω̇ = m: the angular acceleration is J⁻¹ m with J the
  // half tank's inertia about its (shifted) centre of mass.
  const Vec3 alpha = half.inertia.inverse() * torque;
  const Vec3 alpha_old = (v.inertia * (half.mass / v.mass)).inverse() * torque;  // the old uniform scaling
  INFO("ω̇ " << world.state(0).angular_acceleration.transpose() << ", tank model " << alpha.transpose()
            << ", uniform scaling " << alpha_old.transpose());
  REQUIRE((world.state(0).angular_acceleration - alpha).norm() < 1e-9 * alpha.norm());
  REQUIRE((alpha - alpha_old).norm() > 0.01 * alpha.norm());
  // The centre of mass stays at rest (the couples have no resultant), so the geometric centre,
  // 0.37 mm from it, moves at ω × (−R c).
  REQUIRE(world.state(0).com_acceleration.norm() < 1e-12);
  const Mat3 body_to_global = theta(world.state(0).attitude).transpose();
  const Vec3 w_global = body_to_global * world.state(0).rate;
  REQUIRE((world.state(0).velocity - w_global.cross(-(body_to_global * half.center_of_mass))).norm() < 1e-15);
}
