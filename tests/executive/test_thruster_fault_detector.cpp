// Thruster fault detection from the IMU (thruster_fault_detector.hpp), on IMU samples this test
// computes itself from rigid-body dynamics (Euler's equations integrated at 0.1 ms, the
// accelerometers' lever arms included), and in flight: a stuck-open thruster found within 1 s and
// the test aborted, nominal flights never flagged.
#include <array>
#include <random>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "../support/temp_file.hpp"
#include "scenario_support.hpp"
#include "simulation.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/executive/thruster_fault_detector.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

VehicleModel flight() { return load_vehicle(config::resolve("vehicles", "flight")); }

// A body under constant body-frame force F and torque T (about the centre of mass), from rest,
// sampled like the IMU at 100 Hz; with noise when `rng` is given.
struct Body {
  const VehicleModel& v;
  Vec3 force = Vec3::Zero(), torque = Vec3::Zero();
  Vec3 w = Vec3::Zero();
  double t = 0.0;
  std::mt19937* rng = nullptr;
  Vec3 table = Vec3::Zero();  // a constant specific force the thrusters do not make (the lab table's normal)

  hal::ImuSample sample() {
    // Advance 10 ms in 0.1 ms steps (RK2 on Euler's equations).
    const Mat3& J = v.inertia;
    Vec3 wdot = Vec3::Zero();
    for (int k = 0; k < 100; ++k) {
      const double h = 1e-4;
      const Vec3 k1 = J.inverse() * (torque - w.cross(J * w));
      const Vec3 wm = w + 0.5 * h * k1;
      wdot = J.inverse() * (torque - wm.cross(J * wm));
      w += h * wdot;
      t += h;
    }
    hal::ImuSample s;
    s.t_us = static_cast<hal::Micros>(std::llround(t * 1e6));
    std::normal_distribution<double> an(0.0, 7e-4), gn(0.0, 3e-3);
    const Vec3 a = force / v.mass + table;
    for (std::size_t i = 0; i < 3; ++i) {
      const Vec3 r = v.imu.accelerometers[i].position - v.center_of_mass;
      const Vec3 specific = a + wdot.cross(r) + w.cross(w.cross(r));
      s.accel[i] = v.imu.accelerometers[i].axis.dot(specific) + (rng ? an(*rng) : 0.0);
      s.gyro[i] = w[static_cast<Eigen::Index>(i)] + (rng ? gn(*rng) : 0.0);
    }
    return s;
  }
};

Vec3 thruster_force(const VehicleModel& v, int id) { return v.thrust * v.thruster(id).direction; }
Vec3 thruster_torque(const VehicleModel& v, int id) {
  return (v.thruster(id).position - v.center_of_mass).cross(thruster_force(v, id));
}

// Feeds windows of samples; returns the window count at which the detector confirmed a fault (0: none).
int windows_until_fault(exec::ThrusterFaultDetector& d, Body& b, const std::array<double, kThrusterCount>& thrust_s,
                        int max_windows, std::optional<exec::ThrusterFault>& out) {
  for (int w = 1; w <= max_windows; ++w) {
    do d.add_imu(b.sample());
    while (!d.window_ready());
    out = d.end_window(thrust_s);
    if (out) return w;
  }
  return 0;
}

}  // namespace

TEST_CASE("a thruster pushing uncommanded is found, by number, in five windows", "[executive][fault_detection]") {
  const VehicleModel v = flight();
  for (int id = 1; id <= kThrusterCount; ++id) {
    INFO("thruster " << id);
    exec::ThrusterFaultDetector d(v, exec::FaultDetectorConfig{});
    Body b{v};
    b.force = thruster_force(v, id);
    b.torque = thruster_torque(v, id);
    std::optional<exec::ThrusterFault> f;
    const int at = windows_until_fault(d, b, {}, 20, f);
    REQUIRE(at == 5);  // 0.5 s: persist_windows of 0.1 s
    REQUIRE(f->thruster == id);
    REQUIRE(f->kind == exec::ThrusterFaultKind::StuckOpen);
    REQUIRE(f->strength == Approx(1.0).margin(0.1));
  }
}

TEST_CASE("commanded thrust that the IMU confirms is no fault, with sensor noise", "[executive][fault_detection]") {
  const VehicleModel v = flight();
  std::mt19937 rng(7);
  exec::ThrusterFaultDetector d(v, exec::FaultDetectorConfig{});
  Body b{v};
  b.rng = &rng;
  // Thrusters 1 and 9 fire 40 % of every window (as the valve counters would say); the body
  // feels the mean of it.
  std::array<double, kThrusterCount> thrust_s{};
  thrust_s[0] = thrust_s[8] = 0.04;
  b.force = 0.4 * (thruster_force(v, 1) + thruster_force(v, 9));
  b.torque = 0.4 * (thruster_torque(v, 1) + thruster_torque(v, 9));
  std::optional<exec::ThrusterFault> f;
  REQUIRE(windows_until_fault(d, b, thrust_s, 100, f) == 0);
  REQUIRE(d.windows() == 100);
  // And nothing at all, nothing commanded.
  exec::ThrusterFaultDetector quiet(v, exec::FaultDetectorConfig{});
  Body still{v};
  still.rng = &rng;
  REQUIRE(windows_until_fault(quiet, still, {}, 100, f) == 0);
}

TEST_CASE("a thruster commanded that gives nothing is stuck closed, not its partner stuck open",
          "[executive][fault_detection]") {
  // Thruster 5 and its back-to-back partner have opposite wrenches: the residual's direction fits
  // both; its size (0.7 of a thruster, the commanded duty, not the whole one a stuck-open valve
  // gives) names thruster 5.
  const VehicleModel v = flight();
  exec::ThrusterFaultDetector d(v, exec::FaultDetectorConfig{});
  Body b{v};  // nothing happens
  std::array<double, kThrusterCount> thrust_s{};
  thrust_s[4] = 0.07;  // thruster 5 open 70 % of each window
  std::optional<exec::ThrusterFault> f;
  REQUIRE(windows_until_fault(d, b, thrust_s, 20, f) == 5);
  REQUIRE(f->thruster == 5);
  REQUIRE(f->kind == exec::ThrusterFaultKind::StuckClosed);
  REQUIRE(f->strength == Approx(0.7).margin(0.05));
}

TEST_CASE("a stuck-open thruster is named even while the controller fires its partner against it",
          "[executive][fault_detection]") {
  const VehicleModel v = flight();
  const int partner = v.pairs[0].negative;  // the pair (1, 7) of Table 2.3: thruster 1's partner
  REQUIRE(v.pairs[0].positive == 1);
  exec::ThrusterFaultDetector d(v, exec::FaultDetectorConfig{});
  Body b{v};
  // Thruster 1 stuck open, its partner commanded at 60 %: the body feels 40 % of thruster 1.
  std::array<double, kThrusterCount> thrust_s{};
  thrust_s[static_cast<std::size_t>(partner - 1)] = 0.06;
  b.force = 0.4 * thruster_force(v, 1);
  b.torque = 0.4 * thruster_torque(v, 1);
  std::optional<exec::ThrusterFault> f;
  REQUIRE(windows_until_fault(d, b, thrust_s, 20, f) == 5);
  REQUIRE(f->thruster == 1);
  REQUIRE(f->kind == exec::ThrusterFaultKind::StuckOpen);
}

TEST_CASE("on the lab table the glass's push is not a thruster", "[executive][fault_detection]") {
  const VehicleModel v = flight();
  exec::FaultDetectorConfig c;
  c.planar = true;
  exec::ThrusterFaultDetector d(v, c);
  Body b{v};
  b.table = Vec3(0.0, 0.0, 9.81);  // the air bearing holds the sphere up: +g along body z
  std::optional<exec::ThrusterFault> f;
  REQUIRE(windows_until_fault(d, b, {}, 50, f) == 0);
  // A horizontal thruster is still found there (thruster 1 pushes along +x, Table 2.3).
  exec::ThrusterFaultDetector d2(v, c);
  Body b2{v};
  b2.table = b.table;
  b2.force = thruster_force(v, 1);
  b2.torque = thruster_torque(v, 1);
  REQUIRE(std::fabs(v.thruster(1).direction.z()) < 1e-9);
  REQUIRE(windows_until_fault(d2, b2, {}, 20, f) == 5);
  REQUIRE(f->thruster == 1);
}

TEST_CASE("in flight: a thruster stuck open at 20 s is found within 1 s and the test is aborted, naming it",
          "[executive][fault_detection]") {
  YAML::Node doc = YAML::LoadFile(test::config_table("example1_waypoints.yaml"));
  YAML::Node fault;
  fault["thruster"] = 3;
  fault["type"] = "stuck_open";
  fault["at"] = 20.0;
  doc["spheres"][0]["faults"].push_back(fault);
  YAML::Emitter e;
  e << doc;
  test::TempFile table("stuck_open.yaml", e.c_str());
  sim::Simulation s(test::lockstep_options(table.path()));
  const sim::SimSummary r = s.run();
  REQUIRE(r.spheres.size() == 1);
  const sim::SphereSummary& sp = r.spheres[0];
  REQUIRE(sp.thruster_fault == 3);
  REQUIRE(sp.thruster_fault_kind == "stuck open");
  REQUIRE(sp.thruster_fault_at_s > 20.0);
  REQUIRE(sp.thruster_fault_at_s < 21.0);
  REQUIRE(sp.tests_completed == 0);
  REQUIRE(r.exit_code == 1);
  bool named = false;
  for (const std::string& f : r.failures) named = named || f.find("thruster 3 stuck open") != std::string::npos;
  REQUIRE(named);
  REQUIRE(sim::to_json(r)["spheres"][0]["thruster_fault"]["thruster"] == 3);
  // After the abort the valve keeps firing and spins the sphere past the gyro range; PADS loses it
  // again and again. Its estimate stays in the room (lost_estimate.hpp: held inside the volume
  // once 0.25 m past a wall) — before, it ran 283 km away.
  const Testbed& tb = s.plant().scenario().testbed;
  for (const exec::TelemetryRecord& rec : s.memory(1).records)
    for (std::size_t i = 0; i < 3; ++i) {
      INFO("t = " << rec.time << " s");
      REQUIRE(rec.estimate[i] >= tb.volume_min[static_cast<Eigen::Index>(i)] - 0.3);
      REQUIRE(rec.estimate[i] <= tb.volume_max[static_cast<Eigen::Index>(i)] + 0.3);
    }
  REQUIRE(sp.reacquisitions > 0);
  REQUIRE(sp.estimation_error_max_m < (tb.volume_max - tb.volume_min).norm() + 0.6);
}

TEST_CASE("in flight: nominal flights of examples 1-3 raise no thruster fault", "[executive][fault_detection]") {
  // Two seeds each here (the quick suite); README ("Thruster fault detection") gives the
  // 100-seed figure and the command that flies it.
  for (const char* t : {"example1_waypoints.yaml", "example2_formation.yaml", "example3_triangle.yaml",
                        "example1_waypoints_lab.yaml"}) {
    for (std::uint64_t seed = 1; seed <= 2; ++seed) {
      INFO(t << " seed " << seed);
      sim::SimOptions o = test::lockstep_options(test::config_table(t));
      o.seed = seed;
      sim::Simulation s(o);
      const sim::SimSummary r = s.run();
      for (const sim::SphereSummary& sp : r.spheres) {
        INFO("sphere " << sp.id << ": thruster " << sp.thruster_fault << " " << sp.thruster_fault_kind << " at "
                       << sp.thruster_fault_at_s);
        REQUIRE(sp.thruster_fault == 0);
      }
    }
  }
}
