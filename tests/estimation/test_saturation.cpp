// Gyro saturation. The flight gyros measure ±50°/s = 0.873 rad/s (Section 3.2.1);
// beyond it the plant clips the reading and sets hal::ImuSample::gyro_saturated. Both filters must
// notice it and keep a usable attitude: the rate about a saturated axis from Euler's equations
// (Eqs. 3.44–3.47) driven by the commanded torque, the covariance grown, the next global update
// trusted.
//
// Expected values come from rigid-body physics (an RK4 integration of Eq. 3.44 for the unit test;
// the plant's truth for the closed loops), and the bounds required of it: attitude error ≤ 10°
// through a 180° slew flown with the shipped gains, ≤ 3° two global updates after the rate is back
// inside the range. Before this work the same runs peaked at 25–28° (thesis) and 55–60° (MEKF) in
// the slew and at 50° / 141° in the spin-up.
#include <cmath>
#include <functional>

#include <catch2/catch.hpp>

#include "attitude_loop.hpp"
#include "pads_harness.hpp"
#include "spheres/estimation/mekf.hpp"
#include "spheres/estimation/propagation.hpp"
#include "spheres/plant/imu_model.hpp"

using namespace spheres;
using estimation::FilterKind;
using estimation::InertialPropagator;

namespace {

constexpr double kDeg = M_PI / 180.0;

/// A flight sphere at rest in the middle of the ISS volume, identity attitude.
plant::PlantScenario at_rest(bool noise) {
  plant::PlantScenario sc = test::pads_scenario("pads_drift.yaml");
  if (!noise) sc = test::quiet(sc);
  sc.spheres[0].initial.position = Vec3(1.0, 1.0, 1.0);
  sc.spheres[0].initial.velocity.setZero();
  sc.spheres[0].initial.rate.setZero();
  sc.spheres[0].initial.attitude = Quaternion::identity();
  return sc;
}

/// Eq. 3.44, J ω̇ = −[ω×] J ω + m, by RK4 in fine steps.
Vec3 euler_rk4(Vec3 w, const Mat3& J, const Vec3& m, double T, int steps) {
  const Mat3 Jinv = J.inverse();
  auto f = [&](const Vec3& x) -> Vec3 { return Jinv * (m - x.cross(J * x)); };
  const double h = T / steps;
  for (int i = 0; i < steps; ++i) {
    const Vec3 k1 = f(w), k2 = f(w + 0.5 * h * k1), k3 = f(w + 0.5 * h * k2), k4 = f(w + h * k3);
    w += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return w;
}

}  // namespace

TEST_CASE("gyro saturation: the rate about a saturated axis follows Euler's equations (Eqs. 3.44–3.47)",
          "[estimation][saturation][propagation]") {
  const plant::PlantScenario sc = at_rest(false);
  const VehicleModel& v = sc.spheres[0].vehicle;
  const double range = v.imu.gyro_range;
  REQUIRE(range == Approx(50.0 * kDeg));
  InertialPropagator prop(v, sc.testbed);
  // The largest torque about +z: the couple of thrusters 3 and 10, 2·φ·0.097 m (Table 2.3).
  REQUIRE(prop.torque_max().z() == Approx(2.0 * v.thrust * 0.097));
  const Vec3 m(0.0, 0.0, prop.torque_max().z());
  State s0;
  s0.rate = Vec3(0.3, 0.0, 0.9);  // z already beyond the range
  prop.reset(s0, 0);
  prop.set_torque(Vec3(0.0, 0.0, 1.0));  // more than the thrusters can do: limited to the couple
  REQUIRE(prop.torque().z() == Approx(m.z()));
  // Truth: Eq. 3.44 from s0.rate. The x and y gyros read it; z is clipped at the range and flagged.
  Vec3 w = s0.rate;
  plant::BodyState b;
  for (int k = 1; k <= 100; ++k) {
    w = euler_rk4(w, v.inertia, m, 0.01, 20);
    b.rate = w;
    hal::ImuSample s;
    s.t_us = k * 10000;
    s.accel = plant::specific_force(v, b, Vec3::Zero());
    s.gyro = {w.x(), w.y(), range};
    s.gyro_saturated = 0b100;
    const InertialPropagator::Step st = prop.propagate(s, Vec3::Zero(), Vec3::Zero());
    REQUIRE(st.saturated == 0b100);
  }
  // 1 s at 0.88 rad/s² about z: the truth reached 1.78 rad/s; the clipped gyro says 0.873.
  INFO("truth " << w.transpose() << ", estimate " << prop.state().rate.transpose());
  REQUIRE(w.z() > 1.7);
  REQUIRE(prop.saturated());
  REQUIRE(std::fabs(prop.state().rate.z() - w.z()) < 1e-3);
  REQUIRE(prop.state().rate.x() == Approx(w.x()));  // measured axes keep the gyros
  REQUIRE(prop.state().rate.y() == Approx(w.y()));

  // A saturated reading bounds the rate: a model that brakes below the range while the gyro still
  // reads the range is held at the range.
  prop.set_torque(-m);
  for (int k = 101; k <= 300; ++k) {
    hal::ImuSample s;
    s.t_us = k * 10000;
    s.accel = plant::specific_force(v, b, Vec3::Zero());
    s.gyro = {w.x(), w.y(), range};
    s.gyro_saturated = 0b100;
    prop.propagate(s, Vec3::Zero(), Vec3::Zero());
  }
  REQUIRE(prop.state().rate.z() == Approx(range));
  // Back inside the range the gyro is used again, and the flag clears.
  hal::ImuSample s;
  s.t_us = 3010000;
  s.gyro = {0.0, 0.0, 0.5};
  prop.propagate(s, Vec3::Zero(), Vec3::Zero());
  REQUIRE_FALSE(prop.saturated());
  REQUIRE(prop.state().rate.z() == Approx(0.5));
}

TEST_CASE("gyro saturation: an open-loop spin-up past the range is flagged, and both filters are within 3° two "
          "global updates after the rate is back inside it",
          "[estimation][saturation]") {
  // Full x and z couples for 2 s (ω_x → 1.6, ω_z → 1.8 rad/s; ω × Jω drives y), coast 2 s, the
  // opposite couples for 2 s. Noise-free sensors (the ultrasound's deterministic bias kept): the
  // thesis filter's own attitude noise would otherwise be of the size of the 3° bound.
  const plant::PlantScenario sc = at_rest(false);
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    plant::Plant p(sc);
    auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
    est->initialize(test::rough_start(sc.testbed), 0);
    test::AttitudeLoop loop(p, *est);
    const Vec3 couple(loop.max_torque().x(), 0.0, loop.max_torque().z());
    loop.open_loop = [couple](double t) -> Vec3 {
      if (t >= 3.0 && t < 5.0) return couple;
      if (t >= 7.0 && t < 9.0) return -couple;
      return Vec3::Zero();
    };
    loop.run(16.0);

    const double range = sc.spheres[0].vehicle.imu.gyro_range;
    double peak_rate = 0.0, last_flag = 0.0;
    int flagged = 0, mismatched = 0;
    for (const test::LoopSample& s : loop.samples) {
      peak_rate = std::max(peak_rate, s.true_rate);
      if (s.saturated_flag) {
        ++flagged;
        last_flag = s.t;
      }
      mismatched += s.saturated_flag != s.estimator_saturated ? 1 : 0;
    }
    REQUIRE(peak_rate > 2.0 * range);  // really past the range
    REQUIRE(flagged > 300);            // ≥ 3 s at 100 Hz
    REQUIRE(mismatched == 0);          // gyro_saturated() follows the flag sample by sample
    REQUIRE_FALSE(est->gyro_saturated());
    // Two global updates after the last saturated sample.
    int after = 0;
    double t2 = -1.0;
    for (double t : loop.update_times)
      if (t > last_flag && ++after == 2) t2 = t;
    REQUIRE(t2 > 0.0);
    const double during = test::peak_attitude_error(loop.samples, 3.0, last_flag);
    const double settled = test::peak_attitude_error(loop.samples, t2, 16.0);
    INFO("saturated " << 3.0 << "–" << last_flag << " s: peak error " << during / kDeg << "°; from the 2nd update after ("
                      << t2 << " s): peak " << settled / kDeg << "°");
    CHECK(during <= 10.0 * kDeg);
    CHECK(settled <= 3.0 * kDeg);
  }
}

TEST_CASE("gyro saturation: a 180° yaw flown on the estimate with the shipped gains keeps the attitude error ≤ 10°",
          "[estimation][saturation][loop]") {
  // control_attitude_nlpd's law with gains 0.03 / 0.06 and no rate limit (the worst case: the
  // demand kp·π/kd = 1.57 rad/s), at 10 Hz, global updates at the default 1 Hz, the plant's noise.
  for (const int seed : {1, 2, 3}) {
    for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
      for (const double told : {1.0, 0.8}) {  // the torque handed over exactly, and 20 % low
        plant::PlantScenario sc = at_rest(true);
        sc.seed = static_cast<std::uint64_t>(seed);
        plant::Plant p(sc);
        auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
        est->initialize(test::rough_start(sc.testbed), 0);
        test::AttitudeLoop loop(p, *est);
        loop.told_scale = told;
        loop.run(3.0);  // acquire
        loop.closed_loop = true;
        loop.target = Quaternion(0.0, 0.0, 1.0, 0.0);  // 180° about z
        loop.run(37.0);
        double peak_rate = 0.0;
        int flagged = 0;
        for (const test::LoopSample& s : loop.samples) {
          peak_rate = std::max(peak_rate, s.true_rate);
          flagged += s.saturated_flag ? 1 : 0;
        }
        const double peak = test::peak_attitude_error(loop.samples, 2.0, 40.0);
        const double final_error = rotation_angle(attitude_error(loop.target, p.truth(1).attitude));
        INFO(estimation::filter_name(kind) << " seed " << seed << " torque told ×" << told << ": peak rate " << peak_rate
                                           << " rad/s, " << flagged << " saturated samples, peak estimation error "
                                           << peak / kDeg << "°, final pointing error " << final_error / kDeg << "°");
        REQUIRE(peak_rate > sc.spheres[0].vehicle.imu.gyro_range);  // the slew saturates the gyro
        REQUIRE(flagged > 50);
        CHECK(peak <= 10.0 * kDeg);
        CHECK(final_error < 5.0 * kDeg);  // and the slew completes
      }
    }
  }
}

TEST_CASE("gyro saturation: the mekf's attitude covariance grows while saturated and the next update shrinks it",
          "[estimation][saturation][mekf]") {
  // A full z couple for 2.5 s with no global update (the IMU alone reaches the filter): the gyro
  // saturates after ~1 s (0.873 rad/s at 0.88 rad/s²). While saturated, the modelled rate's 1σ
  // starts at rate_sigma0 = 0.02 rad/s and grows by torque_sigma·|J⁻¹m| + accel_sigma =
  // 0.1·0.879 + 0.05 rad/s² per second, and the attitude's 1σ about z by that 1σ per second: over
  // T saturated seconds at least 0.02 T + ½ 0.138 T². Then the opposite couple with updates on.
  const plant::PlantScenario sc = at_rest(false);
  plant::Plant p(sc);
  auto est = estimation::make_estimator(test::pads_config(FilterKind::Mekf), sc.spheres[0].vehicle, sc.testbed, 1);
  est->initialize(test::rough_start(sc.testbed), 0);
  auto* mekf = dynamic_cast<estimation::Mekf*>(est.get());
  REQUIRE(mekf != nullptr);
  auto sigma_z = [mekf] { return std::sqrt(mekf->covariance()(estimation::kAtt + 2, estimation::kAtt + 2)); };
  test::AttitudeLoop loop(p, *est);
  loop.flash_hz = 2.0;
  loop.run(3.0);
  const double sigma_before = sigma_z();
  const double tz = loop.max_torque().z();
  const Vec3 couple(0.0, 0.0, tz);
  struct ImuOnly : hal::HardwareListener {
    estimation::Estimator* e = nullptr;
    Vec3 torque = Vec3::Zero();
    int saturated = 0;
    void on_imu(const hal::ImuSample& s) override {
      e->set_commanded_torque(torque);
      e->propagate(s);
      saturated += e->gyro_saturated() ? 1 : 0;
    }
    void on_ir(const hal::IrEvent&) override {}
    void on_tof(const hal::TofFrame&) override {}
    void on_radio(const hal::RadioPacket&) override {}
  } imu_only;
  imu_only.e = est.get();
  imu_only.torque = couple;
  p.hardware(1).set_listener(&imu_only);
  p.hardware(1).set_valves({p.tick(), static_cast<std::uint16_t>((1U << 2) | (1U << 9))});  // 3 + 10: +z couple
  for (int k = 0; k < 2500; ++k) p.step();
  p.hardware(1).set_valves({p.tick(), 0});
  const double sigma_after = sigma_z();
  const double T = imu_only.saturated * 0.01;
  INFO("σ_θz " << sigma_before << " rad before, " << sigma_after << " rad after " << T << " s saturated");
  REQUIRE(T > 1.3);
  REQUIRE(sigma_after - sigma_before >= 0.02 * T + 0.5 * (0.1 * tz / sc.spheres[0].vehicle.inertia(2, 2) + 0.05) * T * T);
  // The opposite couple with the loop (and its updates at 2 Hz) back on.
  p.hardware(1).set_listener(&loop);
  loop.open_loop = [tz](double t) { return Vec3(0.0, 0.0, t >= 5.5 && t < 8.0 ? -tz : 0.0); };
  loop.run(8.0);
  REQUIRE_FALSE(est->gyro_saturated());
  INFO("σ_θz at the end " << sigma_z() << " rad, attitude error " << loop.samples.back().attitude_error / kDeg << "°");
  REQUIRE(sigma_z() < 0.01);
  REQUIRE(loop.samples.back().attitude_error < 3.0 * kDeg);
}
