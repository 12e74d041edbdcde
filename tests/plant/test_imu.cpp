// IMU (Section 3.2.1): accelerometers at their mounting points against the analytic specific
// force, gyro saturation, the 1-g table's reaction, and the noise model's statistics.
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

struct Recorder : hal::HardwareListener {
  std::vector<hal::ImuSample> imu;
  std::vector<hal::IrEvent> ir;
  std::vector<hal::TofFrame> tof;
  std::vector<hal::RadioPacket> radio;
  void on_imu(const hal::ImuSample& s) override { imu.push_back(s); }
  void on_ir(const hal::IrEvent& e) override { ir.push_back(e); }
  void on_tof(const hal::TofFrame& f) override { tof.push_back(f); }
  void on_radio(const hal::RadioPacket& p) override { radio.push_back(p); }
};

// A tumble with a full inertia tensor, off-centre accelerometers and a moved centre of mass, noise
// free: ω, ω̇ and the centripetal terms all change over each sample period.
plant::PlantScenario tumbling_noise_free() {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  auto& s = sc.spheres[0];
  s.vehicle.inertia << 0.0230, 0.0010, -0.0005, 0.0010, 0.0262, 0.0003, -0.0005, 0.0003, 0.0194;
  s.vehicle.center_of_mass = Vec3(0.002, -0.001, 0.0015);
  s.initial.rate = Vec3(0.5, -0.3, 0.4);
  s.initial.attitude = normalized(Quaternion(0.1, -0.2, 0.3, 0.9));
  return sc;
}

// Two worlds and their IMUs from the same scenario: one flies stretches, the other every step alone.
struct StretchedAndStepwise {
  explicit StretchedAndStepwise(const plant::PlantScenario& sc)
      : s(sc.spheres[0]),
        stretched_world(sc.testbed, sc.spheres),
        step_world(sc.testbed, sc.spheres),
        stretched_imu(s.vehicle, s.hardware, plant::RandomStream(1, 2)),
        step_imu(s.vehicle, s.hardware, plant::RandomStream(1, 2)) {
    stretched_imu.start(stretched_world.state(0));
    step_imu.start(step_world.state(0));
  }
  // After both worlds' step k: each IMU takes it (the stretched one a stretch whole when it ends,
  // as Plant::step does), and at every 10th step both sample and their differences are kept.
  // True when the stretched world's step was inside a stretch.
  bool take_step(int k) {
    plant::QuietStretch q;
    if (stretched_world.take_quiet(0, q)) stretched_imu.accumulate(q);
    const bool in_stretch = stretched_world.stepped_quietly(0);
    if (!in_stretch) stretched_imu.accumulate(stretched_world.state(0), stretched_world.gravity());
    step_imu.accumulate(step_world.state(0), step_world.gravity());
    if (k % 10 == 0) {
      REQUIRE(stretched_imu.accumulated_steps() == 10);  // no stretch straddles a sample
      const hal::ImuSample a = stretched_imu.sample(k * 1000, 0.01), b = step_imu.sample(k * 1000, 0.01);
      for (std::size_t i = 0; i < 3; ++i) {
        worst_accel = std::max(worst_accel, std::fabs(a.accel[i] - b.accel[i]));
        worst_gyro = std::max(worst_gyro, std::fabs(a.gyro[i] - b.gyro[i]));
        largest_accel = std::max(largest_accel, std::fabs(b.accel[i]));
      }
    }
    return in_stretch;
  }
  const plant::SphereSetup& s;
  plant::World stretched_world, step_world;
  plant::ImuModel stretched_imu, step_imu;
  double worst_accel = 0.0, worst_gyro = 0.0, largest_accel = 0.0;
};

}  // namespace

TEST_CASE("accelerometers on a spinning, translating sphere read ω × (ω × r) and F/m", "[plant][imu]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  auto& s = sc.spheres[0];
  const double wz = 0.5;
  s.vehicle.inertia = Mat3(Eigen::Vector3d(0.023, 0.0242, 0.0214).asDiagonal());
  s.initial.rate = Vec3(0.0, 0.0, wz);       // about a principal axis: steady spin, ω̇ = 0
  s.initial.velocity = Vec3(0.05, -0.02, 0.01);
  plant::Plant p(sc);
  Recorder rec;
  p.hardware(1).set_listener(&rec);
  p.run_until(1.0);
  REQUIRE(rec.imu.size() == 100);  // 100 Hz
  REQUIRE(rec.imu.front().t_us == 10000);
  for (const auto& smp : rec.imu) {
    for (int i = 0; i < 3; ++i) {
      const auto& a = s.vehicle.imu.accelerometers[static_cast<std::size_t>(i)];
      // ω = (0, 0, wz): ω × (ω × r) = −wz² (r_x, r_y, 0) in the body frame.
      const Vec3 centripetal(-wz * wz * a.position.x(), -wz * wz * a.position.y(), 0.0);
      REQUIRE(smp.accel[static_cast<std::size_t>(i)] == Approx(a.axis.dot(centripetal)).margin(1e-9));
    }
    REQUIRE(smp.gyro[2] == Approx(wz).margin(1e-12));
    REQUIRE(smp.gyro[0] == Approx(0.0).margin(1e-12));
  }

  // Add a pure body-x force from thrusters 1 and 2 (torques cancel): the specific force gains F/m
  // along body x — rotated with the body, which keeps spinning.
  plant::Plant p2(sc);
  Recorder rec2;
  p2.hardware(1).set_listener(&rec2);
  p2.hardware(1).set_valves({0, 0b11});
  p2.run_until(0.5);
  const double f_over_m = 2 * s.vehicle.thrust / p2.thrusters(1).mass();
  const auto& last = rec2.imu.back();
  const auto& ax = s.vehicle.imu.accelerometers[0];
  const Vec3 expected_x = Vec3(f_over_m, 0, 0) + Vec3(-wz * wz * ax.position.x(), -wz * wz * ax.position.y(), 0.0);
  // The plant refreshes the world's mass every 0.1 g of propellant: F/m lags by up to 3e-5.
  REQUIRE(last.accel[0] == Approx(expected_x.x()).epsilon(1e-4));
}

TEST_CASE("angular acceleration shows as ω̇ × r at each accelerometer", "[plant][imu]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  auto& s = sc.spheres[0];
  s.vehicle.inertia = Mat3(Eigen::Vector3d(0.023, 0.0242, 0.0214).asDiagonal());
  plant::Plant p(sc);
  Recorder rec;
  p.hardware(1).set_listener(&rec);
  p.hardware(1).set_valves({0, static_cast<std::uint16_t>((1U << 2) | (1U << 9))});  // 3 and 10: pure +z torque (Table 2.4)
  p.run_until(0.1);
  const auto& smp = rec.imu.back();  // t = 0.1 s: the mean over the sample period (0.09, 0.1] s
  const double alpha = 2 * s.vehicle.thrust * 0.097 / 0.0214;  // Eq. 2.27 torque / Izz
  // ω = α (t − τ) (τ the effective delay) grows linearly, so its period mean is its value at the
  // period's middle, 0.095 s (the instantaneous rate at 0.1 s is 5.6 % higher). ω × (ω × r) with
  // the mean ω is the period mean within α² T² |r| / 12 = 2e-7 m/s².
  const double w = alpha * (0.095 - s.vehicle.solenoid_delay);
  for (int i = 0; i < 3; ++i) {
    const auto& a = s.vehicle.imu.accelerometers[static_cast<std::size_t>(i)];
    const Vec3 r = a.position;
    const Vec3 expected = Vec3(0, 0, alpha).cross(r) + Vec3(0, 0, w).cross(Vec3(0, 0, w).cross(r));
    REQUIRE(smp.accel[static_cast<std::size_t>(i)] == Approx(a.axis.dot(expected)).margin(2e-5));
  }
  REQUIRE(smp.gyro[2] == Approx(w).epsilon(1e-3));
}

TEST_CASE("gyros saturate at ±50°/s and say so", "[plant][imu]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  sc.spheres[0].vehicle.inertia = Mat3(Eigen::Vector3d(0.023, 0.0242, 0.0214).asDiagonal());
  sc.spheres[0].initial.rate = Vec3(1.2, 0.0, -0.3);  // 69°/s about x
  plant::Plant p(sc);
  Recorder rec;
  p.hardware(1).set_listener(&rec);
  p.run_until(0.05);
  const double range = 50.0 * 3.14159265358979323846 / 180.0;
  REQUIRE(rec.imu.back().gyro[0] == Approx(range));
  REQUIRE((rec.imu.back().gyro_saturated & 1U) == 1U);
  REQUIRE((rec.imu.back().gyro_saturated & 4U) == 0U);
  REQUIRE(rec.imu.back().gyro[2] == Approx(-0.3).margin(1e-9));
}

TEST_CASE("on the 1-g table the accelerometers feel the table's reaction", "[plant][imu]") {
  auto sc = test::noise_free(test::scenario("plant_lab.yaml"));
  plant::Plant p(sc);
  Recorder rec;
  p.hardware(1).set_listener(&rec);
  p.run_until(0.5);
  // At rest on the glass: specific force = −g = +9.81 m/s² up (z), plus the tiny in-plane pull of
  // the tilt that the carriage does not resist (free drift has no specific force), minus friction.
  const auto& smp = rec.imu.back();
  REQUIRE(smp.accel[2] == Approx(9.80665).epsilon(1e-6));
  REQUIRE(std::fabs(smp.accel[0]) < 3e-3);
  REQUIRE(std::fabs(smp.accel[1]) < 3e-3);
}

TEST_CASE("IMU noise and bias have the configured statistics", "[plant][imu]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  auto& h = sc.spheres[0].hardware;
  h.accel_bias_walk = h.gyro_bias_walk = 0.0;  // constant biases: the mean is the bias
  plant::Plant p(sc);
  Recorder rec;
  p.hardware(1).set_listener(&rec);
  p.run_until(100.0);  // 10 000 samples
  REQUIRE(rec.imu.size() == 10000);
  for (int i = 0; i < 3; ++i) {
    double sa = 0, sa2 = 0, sg = 0, sg2 = 0;
    for (const auto& smp : rec.imu) {
      sa += smp.accel[static_cast<std::size_t>(i)];
      sa2 += smp.accel[static_cast<std::size_t>(i)] * smp.accel[static_cast<std::size_t>(i)];
      sg += smp.gyro[static_cast<std::size_t>(i)];
      sg2 += smp.gyro[static_cast<std::size_t>(i)] * smp.gyro[static_cast<std::size_t>(i)];
    }
    const double n = static_cast<double>(rec.imu.size());
    const double ma = sa / n, mg = sg / n;
    const double sda = std::sqrt(sa2 / n - ma * ma), sdg = std::sqrt(sg2 / n - mg * mg);
    // Standard deviation within 3 % (σ of a sample σ ≈ σ/√(2n) = 0.7 %); mean = the drawn bias
    // within 4 standard errors.
    REQUIRE(sda == Approx(h.accel_noise).epsilon(0.03));
    REQUIRE(sdg == Approx(h.gyro_noise).epsilon(0.03));
    REQUIRE(std::fabs(ma - p.imu(1).accel_bias()[static_cast<std::size_t>(i)]) < 4 * h.accel_noise / std::sqrt(n));
    REQUIRE(std::fabs(mg - p.imu(1).gyro_bias()[static_cast<std::size_t>(i)]) < 4 * h.gyro_noise / std::sqrt(n));
  }
}

// --- the IMU averages over its sample period -------------------------------------------------------

namespace {

// ∫ level dt of one noise-free pulse whose valve is open over [t_o, t_c] (t_c − t_o > τ + rise/2):
// the force rises linearly over rise_time centred on t_o + τ (Section 2.2, Fig. 2-2), holds φ and
// decays linearly over valve_fall_time after t_c, so the area is (t_c − t_o − τ) + fall/2.
double pulse_area(const plant::SphereSetup& s, double t_o, double t_c) {
  return (t_c - t_o - s.vehicle.solenoid_delay) + 0.5 * s.hardware.valve_fall_time;
}

}  // namespace

TEST_CASE("an accelerometer sample is the mean specific force over its 10 ms period", "[plant][imu][averaging]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  const auto& v = sc.spheres[0].vehicle;
  plant::Plant p(sc);
  Recorder rec;
  p.hardware(1).set_listener(&rec);
  // Thrusters 1 and 2 (both +x, torques cancel): valves open at 11 ms, closed at 19 ms. The force
  // rises from 15.6 ms to 16.4 ms (τ = 5 ms, rise 0.8 ms), holds, and falls to zero by 19.1 ms:
  // all of it inside the sample period (10, 20] ms, none of it in the last millisecond but the tail.
  p.hardware(1).set_valves({11, 0b11});
  p.hardware(1).set_valves({19, 0});
  p.run_until(0.04);
  REQUIRE(rec.imu.size() == 4);
  REQUIRE(rec.imu[1].t_us == 20000);
  const double area = pulse_area(sc.spheres[0], 0.011, 0.019);  // 3.05 ms of full thrust
  const double mean_f = 2 * v.thrust * area / v.mass / 0.010;
  INFO("sample at 20 ms reads " << rec.imu[1].accel[0] << " m/s², period mean " << mean_f
                                << ", force of the last ms " << 2 * v.thrust * 0.5 * sc.spheres[0].hardware.valve_fall_time / 0.001 / v.mass);
  REQUIRE(rec.imu[1].accel[0] == Approx(mean_f).epsilon(1e-6));
  REQUIRE(rec.imu[1].accel[1] == Approx(0.0).margin(1e-12));
  REQUIRE(rec.imu[1].accel[2] == Approx(0.0).margin(1e-12));
  for (std::size_t k : {std::size_t{0}, std::size_t{2}, std::size_t{3}}) REQUIRE(rec.imu[k].accel[0] == Approx(0.0).margin(1e-12));
}

TEST_CASE("under a steady pulse train the mean accelerometer reading is the mean specific force", "[plant][imu][averaging]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  auto& h = sc.spheres[0].hardware;
  h.accel_noise = 7.0e-4;  // white noise on (averages out); the bias is subtracted below
  h.accel_bias = 5.0e-4;
  const auto& v = sc.spheres[0].vehicle;
  plant::Plant p(sc);
  Recorder rec;
  p.hardware(1).set_listener(&rec);
  // Thrusters 1 and 2 pulsed 30 ms every 100 ms, starting 3 ms into each period, for 10 s.
  const int periods = 100;
  for (int k = 0; k < periods; ++k) {
    const hal::Millis t0 = 100 * k + 3;
    p.run_until(static_cast<double>(100 * k) * 1e-3);
    p.hardware(1).set_valves({t0, 0b11});
    p.hardware(1).set_valves({t0 + 30, 0});
  }
  p.run_until(0.1 * periods);
  REQUIRE(rec.imu.size() == static_cast<std::size_t>(10 * periods));
  double sum = 0.0;
  for (const auto& s : rec.imu) sum += s.accel[0];
  const double mean_read = sum / static_cast<double>(rec.imu.size()) - p.imu(1).accel_bias()[0];
  // The truth: the sphere does not rotate, so the mean specific force along body x is Δv / T.
  const double mean_true = p.truth(1).velocity.x() / (0.1 * periods);
  const double mean_analytic = periods * 2 * v.thrust * pulse_area(sc.spheres[0], 0.003, 0.033) / v.mass / (0.1 * periods);
  INFO("mean accelerometer reading " << mean_read << " m/s², mean true specific force " << mean_true
                                     << " (analytic " << mean_analytic << "), ratio " << mean_read / mean_true);
  REQUIRE(mean_true == Approx(mean_analytic).epsilon(1e-3));  // the world agrees with Eq. 2.3's profile
  REQUIRE(mean_read == Approx(mean_true).epsilon(0.01));
}

TEST_CASE("a quiet stretch gives the IMU the means that integrating its steps one by one gives", "[plant][imu][averaging]") {
  // A tumble with a full inertia tensor, off-centre accelerometers and a moved centre of mass: ω,
  // ω̇ and the centripetal terms all change over each sample period. One world integrates every
  // step alone and its IMU adds each step's state; the other flies quiet stretches and its IMU
  // adds each stretch whole (as Plant::step does). Noise-free, the samples must agree.
  const plant::PlantScenario sc = tumbling_noise_free();
  StretchedAndStepwise two(sc);
  int quiet_steps = 0;
  for (int k = 1; k <= 2000; ++k) {
    const std::int64_t next_sample = (k + 9) / 10 * 10;
    two.stretched_world.plan_quiet(0, true, next_sample);
    two.step_world.plan_quiet(0, false, next_sample);
    two.stretched_world.step(0.001);
    two.step_world.step(0.001);
    if (two.take_step(k)) ++quiet_steps;
  }
  const double worst_accel = two.worst_accel, worst_gyro = two.worst_gyro;
  INFO("quiet steps " << quiet_steps << ", worst |Δa| " << worst_accel << " m/s² of " << two.largest_accel << ", |Δg| "
                      << worst_gyro << " rad/s");
  CHECK(quiet_steps == 2000);
  CHECK(two.largest_accel > 0.01);  // the specific force (centripetal here) is far from zero
  // The step-by-step sums use each step's midpoint (second order in the 1 ms step: an error of
  // dt²/12 ω̈ in the mean rate, ~1e-8 here at most); the stretch integrates the interpolant of a
  // fourth-order trajectory. Measured: 2e-11 m/s² and 4e-10 rad/s.
  CHECK(worst_accel < 1e-9);
  CHECK(worst_gyro < 1e-8);
}

TEST_CASE("a powered stretch gives the IMU the means that integrating its steps one by one gives", "[plant][imu][averaging][powered]") {
  // As above, under thrust: a wrench fixed in the body frame for 35 of every 50 steps, with the
  // plant's plan (plan_powered) on one world and every step alone on the other. Inside a stretch
  // the accelerometers' specific force is the wrench's F/m (constant in the body frame) plus the
  // lever-arm terms of the interpolated rotation.
  const plant::PlantScenario sc = tumbling_noise_free();
  StretchedAndStepwise two(sc);
  plant::World &powered_world = two.stretched_world, &step_world = two.step_world;
  int stretched = 0;
  for (int k = 1; k <= 2000; ++k) {
    const std::int64_t next_sample = (k + 9) / 10 * 10;
    const int phase = k % 50;
    const bool on = phase >= 5 && phase < 40;
    powered_world.plan_quiet(0, true, next_sample);
    powered_world.plan_powered(0, k - phase + 40);  // the step the pulse ends
    step_world.plan_quiet(0, false, next_sample);
    for (plant::World* w : {&powered_world, &step_world})
      if (on) w->add_body_force(0, Vec3(0.098, 0.0, 0.0), Vec3(0.0, 0.0965, 0.0));
    powered_world.step(0.001);
    step_world.step(0.001);
    if (two.take_step(k) && on) ++stretched;
  }
  const double worst_accel = two.worst_accel, worst_gyro = two.worst_gyro;
  INFO("stretched pulse steps " << stretched << " of 1400, worst |Δa| " << worst_accel << " m/s² of " << two.largest_accel
                                << ", |Δg| " << worst_gyro << " rad/s");
  CHECK(stretched > 1000);
  CHECK(two.largest_accel > 0.015);  // the thrust's F/m (0.098 N / 3.6 kg = 0.027 m/s² along body x) is in the means
  // The step-by-step sums: each step's mean acceleration (its Δv / dt) turned with the midpoint
  // attitude, second order in ω dt; the stretch has the body-frame F/m exactly. Measured:
  // 1.5e-9 m/s² and 3e-9 rad/s.
  CHECK(worst_accel < 1e-8);
  CHECK(worst_gyro < 1e-8);
}
