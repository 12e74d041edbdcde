// Free flight of the plant against references computed here: an adaptive Dormand–Prince 5(4)
// integrator of Euler's equations and the attitude kinematics at a 1e-13 tolerance (an algorithm
// other than the plant's, with its own step control), the conservation of angular momentum (global
// frame) and kinetic energy, and the impulse of a pulse. The world flies a body that touches
// nothing outside ODE (free_flight.hpp); these bounds are what that buys over ODE's first-order
// step (a 20 s tumble: 5.6e-6 rad/s and 1.8e-5 rad off before).
#include <cmath>

#include <catch2/catch.hpp>
#include <Eigen/Eigenvalues>

#include "plant_fixtures.hpp"
#include "spheres/plant/free_flight.hpp"
#include "spheres/plant/world.hpp"

using namespace spheres;
using plant::World;

namespace {

// y = [ω (body, 3), q (scalar last, global → body, 4)]: J ω̇ = Θ T − ω × Jω for a torque T constant in the
// global frame (zero: torque-free); q̇ = ½ Ω(ω) q (A.27).
using Y = Eigen::Matrix<double, 7, 1>;

Y rhs(const Mat3& J, const Mat3& J_inv, const Y& y, const Vec3& torque_global) {
  const Vec3 w = y.head<3>();
  const Vec4 q = y.tail<4>();
  Y d;
  const Vec3 torque_body = theta(normalized(Quaternion(q))) * torque_global;  // Θ: global → body
  d.head<3>() = J_inv * (torque_body - w.cross(J * w));
  d.tail<4>() = 0.5 * omega_matrix(w) * q;
  return d;
}

// Dormand–Prince 5(4) with the classic step-size control; integrates y' = f(y) to exactly t_end.
template <int N, class F>
Eigen::Matrix<double, N, 1> dopri_of(const F& f, const Eigen::Matrix<double, N, 1>& y0, double t_end, double tol) {
  using V = Eigen::Matrix<double, N, 1>;
  static constexpr double a21 = 1.0 / 5, a31 = 3.0 / 40, a32 = 9.0 / 40, a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9,
                          a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729,
                          a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                          a65 = -5103.0 / 18656, b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784,
                          b6 = 11.0 / 84, e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                          e6 = 22.0 / 525, e7 = -1.0 / 40;
  V y = y0;
  double t = 0.0, h = 1e-3;
  V k1 = f(y);
  while (t < t_end) {
    if (t + h > t_end) h = t_end - t;
    const V k2 = f(V(y + h * (a21 * k1)));
    const V k3 = f(V(y + h * (a31 * k1 + a32 * k2)));
    const V k4 = f(V(y + h * (a41 * k1 + a42 * k2 + a43 * k3)));
    const V k5 = f(V(y + h * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4)));
    const V k6 = f(V(y + h * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5)));
    const V y5 = y + h * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    const V k7 = f(y5);
    const V err = h * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * k7);
    double e = 0.0;
    for (int i = 0; i < N; ++i) e = std::max(e, std::fabs(err[i]) / (tol + tol * std::max(std::fabs(y[i]), std::fabs(y5[i]))));
    if (e <= 1.0) {
      t += h;
      y = y5;
      k1 = k7;  // first same as last
    }
    h *= std::clamp(0.9 * std::pow(std::max(e, 1e-10), -0.2), 0.2, 5.0);
  }
  return y;
}

Y dopri(const Mat3& J, const Y& y0, double t_end, double tol, const Vec3& torque = Vec3::Zero()) {
  const Mat3 J_inv = J.inverse();
  return dopri_of<7>([&](const Y& y) { return rhs(J, J_inv, y, torque); }, y0, t_end, tol);
}

struct Accuracy {
  double rate = 0.0, angle = 0.0, momentum = 0.0, energy = 0.0;
};

// Flies sphere 0 of `sc` torque-free for `seconds`, comparing with the reference every second
// (after `offset` steps first: 0 compares the ends of quiet stretches, a step inside one compares
// the states read from its span).
Accuracy tumble(const plant::PlantScenario& sc, double seconds, int offset = 0) {
  const plant::SphereSetup& s = sc.spheres[0];
  World world(sc.testbed, sc.spheres);
  for (int k = 0; k < offset; ++k) world.step(0.001);
  const Mat3& J = s.vehicle.inertia;
  const Vec3 h0 = theta(s.initial.attitude).transpose() * (J * s.initial.rate);
  const double t0 = 0.5 * s.initial.rate.dot(J * s.initial.rate);
  Y y;
  y << s.initial.rate, s.initial.attitude.v;
  if (offset > 0) y = dopri(J, y, 0.001 * offset, 1e-13);
  Accuracy a;
  const int steps_per_s = 1000;
  for (int sec = 1; sec <= static_cast<int>(seconds); ++sec) {
    for (int k = 0; k < steps_per_s; ++k) world.step(0.001);
    y = dopri(J, y, 1.0, 1e-13);
    y.tail<4>().normalize();
    const plant::BodyState& b = world.state(0);
    const Quaternion q_ref(Vec4(y.tail<4>()));
    a.rate = std::max(a.rate, (b.rate - y.head<3>()).norm());
    a.angle = std::max(a.angle, rotation_angle(attitude_error(b.attitude, q_ref)));
    a.momentum = std::max(a.momentum, (theta(b.attitude).transpose() * (J * b.rate) - h0).norm() / h0.norm());
    a.energy = std::max(a.energy, std::fabs(0.5 * b.rate.dot(J * b.rate) - t0) / t0);
  }
  return a;
}

}  // namespace

TEST_CASE("free flight: a torque-free tumble stays within 1e-9 of an adaptive reference, H and T to 1e-10",
          "[plant][world][free_flight]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  sc.spheres[0].initial.rate = Vec3(0.3, 0.05, 0.02);
  sc.spheres[0].initial.attitude = Quaternion::identity();
  const Accuracy a = tumble(sc, 20.0);
  INFO("|Δω| " << a.rate << " rad/s, attitude " << a.angle << " rad, |ΔH|/H " << a.momentum << ", |ΔT|/T " << a.energy);
  CHECK(a.rate < 1e-9);
  CHECK(a.angle < 1e-9);
  CHECK(a.momentum < 1e-10);
  CHECK(a.energy < 1e-10);
}

TEST_CASE("free flight: the states inside quiet stretches (read from their spans) are as close to the reference",
          "[plant][world][free_flight]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  sc.spheres[0].initial.rate = Vec3(0.3, 0.05, 0.02);
  sc.spheres[0].initial.attitude = Quaternion::identity();
  for (int offset : {3, 7}) {  // a stretch spans World::kMaxQuietSteps = 10 steps: both are inside one
    const Accuracy a = tumble(sc, 10.0, offset);
    INFO("offset " << offset << ": |Δω| " << a.rate << " rad/s, attitude " << a.angle << " rad, |ΔH|/H " << a.momentum
                   << ", |ΔT|/T " << a.energy);
    CHECK(a.rate < 1e-9);
    CHECK(a.angle < 1e-9);
    CHECK(a.momentum < 1e-10);
    CHECK(a.energy < 1e-10);
  }
}

TEST_CASE("free flight: a spin near the intermediate axis (unstable: it flips) follows the reference too",
          "[plant][world][free_flight]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.vehicle.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;  // a full tensor
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(s.vehicle.inertia);  // ascending: column 1 is the intermediate axis
  s.initial.rate = 0.4 * eig.eigenvectors().col(1) + 1e-3 * eig.eigenvectors().col(2);
  s.initial.attitude = normalized(Quaternion(0.1, -0.2, 0.3, 0.9));
  const Accuracy a = tumble(sc, 30.0);
  INFO("|Δω| " << a.rate << " rad/s, attitude " << a.angle << " rad, |ΔH|/H " << a.momentum << ", |ΔT|/T " << a.energy);
  CHECK(a.rate < 1e-9);
  CHECK(a.angle < 1e-9);
  CHECK(a.momentum < 1e-10);
  CHECK(a.energy < 1e-10);
}

TEST_CASE("free flight: a pulse's Δv is F t / m and a couple's Δω its torque integral, to 1e-9", "[plant][world][free_flight]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.vehicle.inertia = Vec3(0.023, 0.024, 0.021).asDiagonal();  // principal body axes: ω stays along x
  s.vehicle.center_of_mass = Vec3::Zero();                       // the origin is the centre of mass
  World world(sc.testbed, sc.spheres);
  const double m = s.vehicle.mass, F = 0.098, t = 0.25;
  const Vec3 c = s.vehicle.center_of_mass;
  for (int k = 0; k < 250; ++k) {
    world.add_body_force(0, Vec3(0.0, 0.0, F), c + Vec3(0.0, 0.0965, 0.0));   // a couple about body x:
    world.add_body_force(0, Vec3(0.0, 0.0, -F), c - Vec3(0.0, 0.0965, 0.0));  // no net force
    world.add_body_force(0, Vec3(F, 0.0, 0.0), c);                            // and a push through the centre of mass
    world.step(0.001);
  }
  const plant::BodyState& b = world.state(0);
  // T = 2 · 0.0965 m · F about −x (r × F with r = +y, F = +z gives +x; the pair doubles it).
  const double dw_expected = 2.0 * 0.0965 * F * t / s.vehicle.inertia(0, 0);
  INFO("rate " << b.rate.transpose() << " vs " << dw_expected);
  CHECK(std::fabs(b.rate.x() - dw_expected) <= 1e-9 * dw_expected);
  CHECK(b.rate.tail<2>().norm() <= 1e-12);
  // The push stays along body x, which turns about x only: Δv = F t / m along global x.
  INFO("velocity " << b.velocity.transpose());
  CHECK(std::fabs(theta(b.attitude).transpose().col(0).dot(Vec3::UnitX()) - 1.0) < 1e-12);
  CHECK(std::fabs(b.velocity.x() - F * t / m) <= 1e-9 * F * t / m);
  CHECK(b.velocity.tail<2>().norm() <= 1e-12);
}

TEST_CASE("free flight: under a torque fixed in the global frame the body follows the reference too",
          "[plant][free_flight]") {
  // A full tensor, a tilted start and a tumble, so that the torque's body components change all the
  // time (it is not along a principal axis and the body turns under it).
  Mat3 J;
  J << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;
  const Quaternion q0 = normalized(Quaternion(0.3, -0.1, 0.2, 0.9));  // ours: global → body, scalar last
  const Vec3 w0(0.2, -0.1, 0.15), torque(0.002, -0.001, 0.0015);     // [rad/s], [N m] global
  plant::FreeBody b;
  b.q = Eigen::Quaterniond(q0.q4(), q0.q1(), q0.q2(), q0.q3());  // Hamilton body → global: the same axis-angle
  b.omega_body = w0;
  Y y;
  y << w0, q0.v;
  double worst_rate = 0.0, worst_angle = 0.0;
  for (int sec = 1; sec <= 5; ++sec) {
    for (int k = 0; k < 1000; ++k) plant::free_flight_step(b, 4.0, J, J.inverse(), Vec3::Zero(), torque, 0.001);
    y = dopri(J, y, 1.0, 1e-13, torque);
    y.tail<4>().normalize();
    const Quaternion q(b.q.x(), b.q.y(), b.q.z(), b.q.w());
    worst_rate = std::max(worst_rate, (b.omega_body - y.head<3>()).norm());
    worst_angle = std::max(worst_angle, rotation_angle(attitude_error(normalized(q), Quaternion(Vec4(y.tail<4>())))));
  }
  INFO("|Δω| " << worst_rate << " rad/s, attitude " << worst_angle << " rad");
  CHECK((b.omega_body - w0).norm() > 0.1);  // the torque changed the motion a lot in 5 s
  CHECK(worst_rate < 1e-9);
  CHECK(worst_angle < 1e-9);
}

TEST_CASE("free flight: under the thrusters' wrench (fixed in the body frame) the body and its powered stretches follow "
          "the reference", "[plant][world][free_flight][powered]") {
  // A tumble with a full tensor and an off-centre force that is not along a principal axis: the
  // force turns with the body (the thrusters are fixed to it), so the centre of mass's path bends.
  // Reference: y = [ω, q (ours), v, p] with J ω̇ = T − ω × Jω, v̇ = Θᵀ a, ṗ = v, a = F/m and T
  // constant in body axes, by Dormand–Prince at 1e-13. The world flies it twice: each step alone
  // (powered_flight_step), and in powered stretches as the plant plans them (every 7 steps).
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& s = sc.spheres[0];
  s.vehicle.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;
  s.vehicle.center_of_mass = Vec3::Zero();
  s.initial.rate = Vec3(0.2, -0.1, 0.15);
  s.initial.attitude = normalized(Quaternion(0.3, -0.1, 0.2, 0.9));
  const Vec3 F(0.098, 0.02, -0.05), point(0.0, 0.0965, 0.03);  // [N], body frame [m]
  const Vec3 torque = point.cross(F);
  const double m = s.vehicle.mass;
  const Mat3 J = s.vehicle.inertia, J_inv = J.inverse();
  using Y13 = Eigen::Matrix<double, 13, 1>;
  auto f = [&](const Y13& y) {
    const Vec3 w = y.head<3>();
    const Vec4 q = y.segment<4>(3);
    Y13 d;
    d.head<3>() = J_inv * (torque - w.cross(J * w));
    d.segment<4>(3) = 0.5 * omega_matrix(w) * q;
    d.segment<3>(7) = theta(normalized(Quaternion(q))).transpose() * (F / m);
    d.tail<3>() = y.segment<3>(7);
    return d;
  };
  World alone(sc.testbed, sc.spheres), stretched(sc.testbed, sc.spheres);
  // A body starts in ODE; the first step takes it out (the wrench of a step begun in ODE is ODE's,
  // fixed in the global frame): one torque-free step first, and the reference starts there.
  alone.step(0.001);
  stretched.step(0.001);
  const plant::BodyState& b0 = alone.state(0);
  Y13 y;
  y << b0.rate, b0.attitude.v, b0.velocity, b0.position;
  std::int64_t k = 1;
  double worst_rate = 0.0, worst_angle = 0.0, worst_v = 0.0, worst_p = 0.0;
  int stretched_steps = 0;
  for (int sec = 1; sec <= 3; ++sec) {
    for (int i = 0; i < 1000; ++i, ++k) {
      alone.plan_quiet(0, false, 0);
      stretched.plan_powered(0, (k / 7 + 1) * 7);
      for (World* w : {&alone, &stretched}) {
        w->add_body_force(0, F, point);
        w->step(0.001);
      }
      if (stretched.stepped_quietly(0)) ++stretched_steps;
      REQUIRE_FALSE(alone.stepped_quietly(0));
    }
    y = dopri_of<13>(f, y, 1.0, 1e-13);
    y.segment<4>(3).normalize();
    const Quaternion q_ref(Vec4(y.segment<4>(3)));
    for (World* w : {&alone, &stretched}) {
      const plant::BodyState& b = w->state(0);

      worst_rate = std::max(worst_rate, (b.rate - y.head<3>()).norm());
      worst_angle = std::max(worst_angle, rotation_angle(attitude_error(b.attitude, q_ref)));
      worst_v = std::max(worst_v, (b.velocity - y.segment<3>(7)).norm());
      worst_p = std::max(worst_p, (b.position - y.tail<3>()).norm());
    }
  }
  const double dv = (alone.state(0).velocity - s.initial.velocity).norm();
  INFO("stretched steps " << stretched_steps << "; |Δω| " << worst_rate << " rad/s, attitude " << worst_angle
                          << " rad, |Δv| " << worst_v << " m/s of " << dv << ", |Δr| " << worst_p << " m");
  CHECK(stretched_steps > 2500);  // 6 of every 7 steps inside a stretch
  CHECK(dv > 0.05);                // the pushes moved it (|F| t / m = 0.09 m/s if it did not turn)
  CHECK(worst_rate < 1e-9);
  CHECK(worst_angle < 1e-9);
  CHECK(worst_v < 1e-9 * dv);
  CHECK(worst_p < 1e-10);
}
