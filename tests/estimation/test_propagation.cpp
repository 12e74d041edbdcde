// PADS propagation at each IMU sample (Section 3.4.2, Eqs. 3.53–3.58): lever-arm
// terms of the off-centre accelerometers (3.2.1), rotation to the global frame, the testbed's
// gravity, exact quaternion propagation from the gyro rates, the covariance of Eq. 3.36, and the
// state history that global updates read.
#include <cmath>

#include <catch2/catch.hpp>

#include "../support/random.hpp"
#include "pads_harness.hpp"
#include "spheres/estimation/measurements.hpp"
#include "spheres/estimation/propagation.hpp"
#include "spheres/plant/imu_model.hpp"

using namespace spheres;
using estimation::InertialPropagator;

namespace {

VehicleModel flight() { return test::pads_scenario("pads_drift.yaml").spheres[0].vehicle; }
Testbed iss() { return test::pads_scenario("pads_drift.yaml").testbed; }
Testbed lab() { return test::pads_scenario("pads_lab.yaml").testbed; }

hal::ImuSample sample(hal::Micros t_us, const std::array<double, 3>& accel, const Vec3& gyro) {
  hal::ImuSample s;
  s.t_us = t_us;
  s.accel = accel;
  s.gyro = {gyro.x(), gyro.y(), gyro.z()};
  return s;
}

// q̇ = ½ Ω(ω(t)) q (A.27) by RK4 with fine steps.
Quaternion rk4(Quaternion q, const std::function<Vec3(double)>& w, double t0, double t1, int steps) {
  const double h = (t1 - t0) / steps;
  auto f = [&](const Vec4& x, double t) -> Vec4 { return 0.5 * omega_matrix(w(t)) * x; };
  Vec4 x = q.v;
  for (int i = 0; i < steps; ++i) {
    const double t = t0 + i * h;
    const Vec4 k1 = f(x, t), k2 = f(x + 0.5 * h * k1, t + 0.5 * h), k3 = f(x + 0.5 * h * k2, t + 0.5 * h),
               k4 = f(x + h * k3, t + h);
    x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return normalized(Quaternion(x));
}

}  // namespace

TEST_CASE("lever arm: the origin's specific force from off-centre accelerometers (3.2.1)", "[estimation][propagation]") {
  VehicleModel v = flight();
  v.center_of_mass = Vec3(0.004, -0.003, 0.002);  // the plant measures lever arms from the CoM
  const estimation::LeverArm lever(v);
  test::Random rnd(31);
  for (int trial = 0; trial < 100; ++trial) {
    plant::BodyState s;
    s.attitude = rnd.unit_quaternion();
    s.rate = rnd.vec3(0.8);
    s.angular_acceleration = rnd.vec3(2.0);
    s.com_acceleration = rnd.vec3(0.1);
    const Vec3 g = trial % 2 ? Vec3(0, 0, -9.80665) : Vec3::Zero();
    const std::array<double, 3> read = plant::specific_force(v, s, g);
    // Rigid body: a_origin = a_cm − Θᵀ (ω̇ × c + ω × (ω × c)); the origin feels Θ (a_origin − g).
    const Vec3& c = v.center_of_mass;
    const Vec3 a_origin =
        s.com_acceleration - theta(s.attitude).transpose() * (s.angular_acceleration.cross(c) + s.rate.cross(s.rate.cross(c)));
    const Vec3 expected = theta(s.attitude) * (a_origin - g);
    const Vec3 got = lever.origin_specific_force(read, Vec3::Zero(), s.rate, s.angular_acceleration);
    REQUIRE((got - expected).norm() < 1e-12);
    // Without the ω-dependent terms the error would be of their size: they are not negligible here.
    const Vec3 raw(read[0], read[1], read[2]);
    REQUIRE((raw - expected).norm() > 1e-3);
    // A body-frame bias is removed as given.
    REQUIRE((lever.origin_specific_force(read, Vec3(0.01, 0.0, -0.02), s.rate, s.angular_acceleration) -
             (expected - Vec3(0.01, 0.0, -0.02))).norm() < 1e-12);
  }
}

TEST_CASE("propagation: quaternion from constant gyro rates is the exact rotation (A.27–A.28)",
          "[estimation][propagation]") {
  const VehicleModel v = flight();
  InertialPropagator prop(v, iss());
  test::Random rnd(32);
  State s0;
  s0.attitude = rnd.unit_quaternion();
  prop.reset(s0, 0);
  const Vec3 w(0.3, -0.2, 0.5);
  // Accelerometers read only the centripetal terms of a spinning, otherwise free body.
  plant::BodyState b;
  b.rate = w;
  for (int k = 1; k <= 200; ++k) {
    b.attitude = compose(from_axis_angle(w, w.norm() * k * 0.01), s0.attitude);
    prop.propagate(sample(k * 10000, plant::specific_force(v, b, Vec3::Zero()), w), Vec3::Zero(), Vec3::Zero());
  }
  // Θ(t) = exp(−[ω×] t) Θ(0): q(t) = q_Δ(ω, |ω| t) * q(0).
  const Quaternion expected = compose(from_axis_angle(w, w.norm() * 2.0), s0.attitude);
  REQUIRE(rotation_angle(attitude_error(expected, prop.state().attitude)) < 1e-9);
  REQUIRE(prop.state().position.norm() < 1e-9);  // the centripetal readings were all removed
  REQUIRE(prop.state().velocity.norm() < 1e-9);
  REQUIRE((prop.state().rate - w).norm() < 1e-12);
  REQUIRE(prop.time_us() == 2000000);
}

TEST_CASE("propagation: accelerating, tumbling body — lever arms, Θᵀ and Eqs. 3.52–3.55", "[estimation][propagation]") {
  // Analytic truth: constant global acceleration a, body rate ω(t) = ω0 + α (t − 0.01 s) after the
  // first sample (ω̇ = α ≠ 0 then): the first sample has no predecessor to difference, so ω̇ = 0 there.
  // The samples are what the IMU reports (the plant's integrate-and-dump): the means of the rate
  // and of the specific force over each 10 ms period, here over 100 sub-steps at their midpoints.
  const VehicleModel v = flight();
  InertialPropagator prop(v, iss());
  const Vec3 a(0.02, -0.01, 0.015), w0(0.2, 0.4, -0.3), alpha(0.05, -0.08, 0.1), r0(1.0, 0.9, 1.1), v0(0.01, 0.02, -0.01);
  const auto w = [&](double t) -> Vec3 { return w0 + alpha * std::max(0.0, t - 0.01); };
  State s0;
  s0.position = r0;
  s0.velocity = v0;
  s0.attitude = from_axis_angle(Vec3(1, 2, 3), 0.7);
  s0.rate = w0;
  prop.reset(s0, 0);
  Quaternion q = s0.attitude;
  for (int k = 1; k <= 300; ++k) {
    const double t = k * 0.01;
    Vec3 rate_sum = Vec3::Zero(), force_sum = Vec3::Zero();
    for (int j = 0; j < 100; ++j) {
      const double t0 = t - 0.01 + j * 1e-4, tm = t0 + 0.5e-4;
      plant::BodyState b;
      b.attitude = rk4(q, w, t0, tm, 1);
      b.rate = w(tm);
      b.angular_acceleration = tm > 0.01 ? alpha : Vec3::Zero();
      b.com_acceleration = a;
      const std::array<double, 3> f = plant::specific_force(v, b, Vec3::Zero());
      rate_sum += b.rate;
      force_sum += Vec3(f[0], f[1], f[2]);
      q = rk4(q, w, t0, t0 + 1e-4, 1);
    }
    const Vec3 fm = force_sum / 100.0;
    prop.propagate(sample(k * 10000, {fm.x(), fm.y(), fm.z()}, rate_sum / 100.0), Vec3::Zero(), Vec3::Zero());
  }
  const double T = 3.0;
  // Period means leave one inexact sample: the second, whose ω̇ comes from the difference of two
  // means across the kink at 0.01 s (α/2 instead of α), so ω̇ × p is off by at most
  // |α| |p|max / 2 for 10 ms: ≤ 2.7e-5 m/s of velocity, carried for 2.98 s: ≤ 8.2e-5 m.
  double p_max = 0.0;
  for (const auto& acc : v.imu.accelerometers) p_max = std::max(p_max, acc.position.norm());
  const double dv = alpha.norm() * p_max / 2.0 * 0.01;
  INFO("position error " << (prop.state().position - (r0 + v0 * T + 0.5 * a * T * T)).norm() << ", velocity error "
                         << (prop.state().velocity - (v0 + a * T)).norm() << ", bound " << dv);
  REQUIRE((prop.state().position - (r0 + v0 * T + 0.5 * a * T * T)).norm() < dv * (T - 0.02) + 2e-6);
  REQUIRE((prop.state().velocity - (v0 + a * T)).norm() < dv + 2e-6);
  REQUIRE(rotation_angle(attitude_error(q, prop.state().attitude)) < 1e-5);
}

TEST_CASE("propagation: the lab table's gravity is removed and the motion kept planar", "[estimation][propagation]") {
  const VehicleModel v = flight();
  SECTION("lab: accelerometers read +g up at rest; nothing moves") {
    InertialPropagator prop(v, lab());
    REQUIRE(prop.planar());
    const Eigen::Vector2d tilt = lab().table.tilt;
    REQUIRE((prop.gravity() - 9.80665 * Vec3(-std::sin(tilt.x()), -std::sin(tilt.y()), -1.0)).norm() < 1e-12);
    State s0;
    s0.position = Vec3(0.6, 0.6, 0.3);
    s0.attitude = from_axis_angle(Vec3::UnitZ(), 0.4);
    prop.reset(s0, 0);
    plant::BodyState b;
    b.attitude = s0.attitude;
    for (int k = 1; k <= 1000; ++k)
      prop.propagate(sample(k * 10000, plant::specific_force(v, b, prop.gravity()), Vec3(0.001, -0.002, 0.0)),
                     Vec3::Zero(), Vec3::Zero());
    REQUIRE((prop.state().position - s0.position).norm() < 1e-9);
    REQUIRE(prop.state().velocity.norm() < 1e-9);
    // Roll and pitch rates cannot exist on the table: the attitude stays a rotation about z.
    REQUIRE(prop.state().attitude.q1() == 0.0);
    REQUIRE(prop.state().attitude.q2() == 0.0);
    REQUIRE(rotation_angle(attitude_error(s0.attitude, prop.state().attitude)) < 1e-12);
  }
  SECTION("the same readings in zero g are a 1-g climb") {
    InertialPropagator prop(v, iss());
    REQUIRE_FALSE(prop.planar());
    prop.reset(State{}, 0);
    plant::BodyState b;
    for (int k = 1; k <= 100; ++k)
      prop.propagate(sample(k * 10000, plant::specific_force(v, b, Vec3(0, 0, -9.80665)), Vec3::Zero()), Vec3::Zero(),
                     Vec3::Zero());
    REQUIRE(prop.state().velocity.z() == Approx(9.80665).epsilon(1e-9));
  }
  SECTION("lab: a rolled initial estimate is projected onto yaw, vertical velocity removed") {
    InertialPropagator prop(v, lab());
    State s0;
    s0.attitude = compose(from_axis_angle(Vec3::UnitX(), 0.1), from_axis_angle(Vec3::UnitZ(), 0.5));
    s0.velocity = Vec3(0.01, 0.0, 0.02);
    prop.reset(s0, 0);
    REQUIRE(prop.state().attitude.q1() == 0.0);
    REQUIRE(prop.state().attitude.q2() == 0.0);
    REQUIRE(prop.state().velocity.z() == 0.0);
  }
}

TEST_CASE("propagation: non-finite, stale and duplicate samples are ignored", "[estimation][propagation]") {
  InertialPropagator prop(flight(), iss());
  prop.reset(State{}, 100000);
  REQUIRE_FALSE(prop.propagate(sample(100000, {0, 0, 0}, Vec3::Zero()), Vec3::Zero(), Vec3::Zero()).ok);
  REQUIRE_FALSE(prop.propagate(sample(50000, {0, 0, 0}, Vec3::Zero()), Vec3::Zero(), Vec3::Zero()).ok);
  REQUIRE_FALSE(prop.propagate(sample(110000, {NAN, 0, 0}, Vec3::Zero()), Vec3::Zero(), Vec3::Zero()).ok);
  REQUIRE_FALSE(prop.propagate(sample(110000, {0, 0, 0}, Vec3(0, INFINITY, 0)), Vec3::Zero(), Vec3::Zero()).ok);
  REQUIRE(prop.propagate(sample(110000, {0.1, 0, 0}, Vec3::Zero()), Vec3::Zero(), Vec3::Zero()).ok);
  REQUIRE(prop.time_us() == 110000);
  REQUIRE(estimation::all_finite(prop.state()));
}

TEST_CASE("covariance: Eq. 3.36 integrated exactly over a sample interval", "[estimation][propagation]") {
  test::Random rnd(33);
  Mat6 M;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) M(i, j) = rnd.uniform(-1.0, 1.0);
  const Mat6 P0 = M * M.transpose() * 1e-4 + Mat6::Identity() * 1e-6;
  const double qr = 2e-4, qv = 3e-4, dt = 0.37;
  Mat6 F = Mat6::Zero();
  F.topRightCorner<3, 3>().setIdentity();  // Eq. 3.58
  Mat6 Q = Mat6::Zero();
  Q.diagonal() << Vec3::Constant(qr), Vec3::Constant(qv);
  auto pdot = [&](const Mat6& P) -> Mat6 { return F * P + P * F.transpose() + Q; };  // Eq. 3.36
  Mat6 P = P0;
  const int n = 1000;
  const double h = dt / n;
  for (int i = 0; i < n; ++i) {
    const Mat6 k1 = pdot(P), k2 = pdot(P + 0.5 * h * k1), k3 = pdot(P + 0.5 * h * k2), k4 = pdot(P + h * k3);
    P += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  Mat6 got = P0;
  estimation::propagate_pv_covariance(got, dt, qr, qv);
  REQUIRE((got - P).norm() < 1e-12);
  REQUIRE((got - got.transpose()).norm() == 0.0);
}

TEST_CASE("state history: interpolation, extrapolation and consistent corrections", "[estimation][propagation]") {
  estimation::StateHistory h;
  const Vec3 w(0.0, 0.0, 0.3), v(0.05, -0.02, 0.01);
  const Quaternion q0 = from_axis_angle(Vec3(1, 1, 0), 0.5);
  auto truth = [&](double t) {
    estimation::Snapshot s;
    s.t_us = static_cast<hal::Micros>(std::llround(t * 1e6));
    s.position = Vec3(1, 1, 1) + v * t;
    s.velocity = v;
    s.attitude = compose(from_axis_angle(w, w.norm() * t), q0);
    s.rate = w;
    return s;
  };
  for (int k = 0; k <= 100; ++k) h.push(truth(k * 0.01));  // 101 > kSize: the oldest are dropped
  REQUIRE(h.size() == estimation::StateHistory::kSize);
  for (double t : {0.995, 0.5555, 0.37, 1.05, 0.2}) {
    const estimation::Snapshot s = h.at(static_cast<hal::Micros>(std::llround(t * 1e6)));
    INFO("t = " << t);
    REQUIRE((s.position - truth(t).position).norm() < 1e-9);
    REQUIRE(rotation_angle(attitude_error(truth(t).attitude, s.attitude)) < 2e-6);
  }
  // A correction at t_ref = 1 s: dr, dv at t_ref, global-frame dg for every attitude.
  const Vec3 dr(0.01, 0.0, -0.02), dv(0.001, 0.002, 0.0);
  const Quaternion dg = from_axis_angle(Vec3(0, 1, 0), 0.01);
  h.correct(dr, dv, dg, 1000000);
  for (int pass = 0; pass < 2; ++pass) {  // lazily applied, then committed: the same answer
    for (double t : {0.99, 0.8, 0.45}) {
      const estimation::Snapshot s = h.at(static_cast<hal::Micros>(std::llround(t * 1e6)));
      REQUIRE((s.position - (truth(t).position + dr - dv * (1.0 - t))).norm() < 1e-9);
      REQUIRE((s.velocity - (v + dv)).norm() < 1e-12);
      REQUIRE(rotation_angle(attitude_error(compose(truth(t).attitude, dg), s.attitude)) < 2e-6);
    }
    h.commit();
  }
}

TEST_CASE("dead reckoning against a noise-free plant: spinning sphere with thrust and torque pulses",
          "[estimation][propagation]") {
  auto sc = test::quiet(test::pads_scenario("pads_drift.yaml"));
  sc.spheres[0].initial.position = Vec3(1.0, 1.0, 1.0);
  plant::Plant p(sc);
  InertialPropagator prop(sc.spheres[0].vehicle, sc.testbed);
  const State s0 = p.truth(1).state();
  prop.reset(s0, 0);
  struct Feed : hal::HardwareListener {
    InertialPropagator* prop;
    void on_imu(const hal::ImuSample& s) override { prop->propagate(s, Vec3::Zero(), Vec3::Zero()); }
    void on_ir(const hal::IrEvent&) override {}
    void on_tof(const hal::TofFrame&) override {}
    void on_radio(const hal::RadioPacket&) override {}
  } feed;
  feed.prop = &prop;
  p.hardware(1).set_listener(&feed);
  // Force edges half-way between IMU samples (valves open 5 ms late and close at once), where the
  // trapezoid over the samples integrates a pulse without error; see the benchmark for arbitrary pulses.
  // Nothing fires before the first sample (which has no predecessor for the trapezoid).
  p.hardware(1).set_valves({10, 0b11});                                                // 1 + 2: +x body force
  p.hardware(1).set_valves({515, 0});
  p.hardware(1).set_valves({520, static_cast<std::uint16_t>((1U << 2) | (1U << 9))});  // 3 + 10: +z torque
  p.hardware(1).set_valves({815, 0});
  p.run_until(2.0);
  p.hardware(1).set_listener(nullptr);
  const plant::BodyState& t = p.truth(1);
  INFO("position error " << (prop.state().position - t.position).norm());
  REQUIRE((t.position - s0.position).norm() > 0.005);  // it really moved
  REQUIRE((prop.state().position - t.position).norm() < 1.5e-4);
  REQUIRE((prop.state().velocity - t.velocity).norm() < 1.5e-4);
  REQUIRE(rotation_angle(attitude_error(t.attitude, prop.state().attitude)) < 2e-4);
}
