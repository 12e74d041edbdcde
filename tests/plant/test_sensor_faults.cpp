// Sensor, beacon and radio faults of a sphere's `faults:` list (plant/scenario.hpp SensorFault):
// each acts over [at, until) and nowhere else. The tables are plant_one_sphere.yaml edited through
// yaml-cpp; the measurements are compared before, during and after each fault.
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "../support/config_error.hpp"
#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

const std::string kTable = std::string(SPHERES_TEST_DATA_DIR) + "/plant_one_sphere.yaml";

plant::PlantScenario with_fault(const YAML::Node& fault) {
  YAML::Node doc = YAML::LoadFile(kTable);
  doc["spheres"][0]["faults"].push_back(fault);
  YAML::Emitter e;
  e << doc;
  return test::noise_free(plant::parse_plant_scenario(config::Node::load_string(e.c_str(), kTable)));
}

YAML::Node fault(const std::string& yaml) { return YAML::Load(yaml); }

struct Recorder : hal::HardwareListener {
  std::vector<hal::ImuSample> imu;
  std::vector<hal::TofFrame> frames;
  std::vector<hal::RadioPacket> radio;
  void on_imu(const hal::ImuSample& s) override { imu.push_back(s); }
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame& f) override { frames.push_back(f); }
  void on_radio(const hal::RadioPacket& p) override { radio.push_back(p); }
};

// Receivers of transmitter tx that heard the frame (face < 0: every face).
int heard(const hal::TofFrame& f, int tx, int face = -1) {
  int n = 0;
  for (int k = 0; k < hal::kFaces; ++k)
    if (face < 0 || k == face) n += __builtin_popcount(f.valid[static_cast<std::size_t>(tx)][static_cast<std::size_t>(k)]);
  return n;
}

// One global frame flashed now, run until it is delivered.
hal::TofFrame frame_now(plant::Plant& p, Recorder& r) {
  const std::size_t before = r.frames.size();
  p.hardware(1).request_ir_flash();
  for (int k = 0; k < 400 && r.frames.size() == before; ++k) p.step();
  REQUIRE(r.frames.size() == before + 1);
  return r.frames.back();
}

}  // namespace

TEST_CASE("a dead beacon pings no sphere from `at` until `until`", "[plant][faults]") {
  plant::Plant p(with_fault(fault("{type: beacon_dead, beacon: 2, at: 1.0, until: 2.0}")));
  Recorder r;
  p.hardware(1).set_listener(&r);
  const hal::TofFrame before = frame_now(p, r);
  p.run_until(1.1);
  const hal::TofFrame during = frame_now(p, r);
  p.run_until(2.1);
  const hal::TofFrame after = frame_now(p, r);
  REQUIRE(heard(before, 1) > 0);
  REQUIRE(heard(during, 1) == 0);
  REQUIRE(heard(after, 1) == heard(before, 1));
  for (int tx : {0, 2, 3, 4}) REQUIRE(heard(during, tx) == heard(before, tx));  // the other beacons ping on
}

TEST_CASE("a dead receiver face hears nothing, the others hear as before", "[plant][faults]") {
  plant::Plant p(with_fault(fault("{type: face_dead, face: -x, at: 1.0}")));
  const int face = 1;  // -x is the second face of flight.yaml
  REQUIRE(p.scenario().spheres[0].vehicle.faces[face].name == "-x");
  Recorder r;
  p.hardware(1).set_listener(&r);
  const hal::TofFrame before = frame_now(p, r);
  p.run_until(1.1);
  const hal::TofFrame during = frame_now(p, r);
  int face_before = 0, face_during = 0, rest_before = 0, rest_during = 0;
  for (int tx = 0; tx < hal::kBeacons; ++tx) {
    face_before += heard(before, tx, face);
    face_during += heard(during, tx, face);
    rest_before += heard(before, tx) - heard(before, tx, face);
    rest_during += heard(during, tx) - heard(during, tx, face);
  }
  REQUIRE(face_before > 0);
  REQUIRE(face_during == 0);
  REQUIRE(rest_during == rest_before);
}

TEST_CASE("bias steps add to one accelerometer or gyro from `at`", "[plant][faults]") {
  for (const bool accel : {true, false}) {
    INFO((accel ? "accelerometer" : "gyro"));
    plant::Plant p(with_fault(fault(accel ? "{type: accel_bias_step, axis: y, step: 0.005, at: 0.5}"
                                          : "{type: gyro_bias_step, axis: z, step: -0.02, at: 0.5}")));
    Recorder r;
    p.hardware(1).set_listener(&r);
    p.run_until(1.0);
    REQUIRE(r.imu.size() >= 90);
    for (const hal::ImuSample& s : r.imu) {
      const double step = s.t_us >= 500000 ? (accel ? 0.005 : -0.02) : 0.0;  // from the sample taken at 0.5 s
      const auto& reading = accel ? s.accel : s.gyro;
      const int axis = accel ? 1 : 2;
      for (int i = 0; i < 3; ++i) REQUIRE(reading[static_cast<std::size_t>(i)] == Approx(i == axis ? step : 0.0).margin(1e-12));
    }
  }
}

TEST_CASE("a radio loss burst loses what the sphere sends and what it should receive, then no more", "[plant][faults]") {
  plant::Plant p(with_fault(fault("{type: radio_loss, at: 1.0, until: 2.0}")));
  Recorder sphere, ground;
  p.hardware(1).set_listener(&sphere);
  p.set_ground_listener(&ground);
  auto exchange = [&](double t) {
    p.run_until(t);
    hal::RadioPacket up;
    up.channel = hal::Channel::STL;
    up.from = 1;
    up.to_mask = hal::kGroundMask;
    up.length = 4;
    REQUIRE(p.hardware(1).radio_send(up));
    hal::RadioPacket down = up;
    down.from = 0;
    down.to_mask = hal::sphere_mask(1);
    REQUIRE(p.ground_send(down));
    const std::size_t g = ground.radio.size(), s = sphere.radio.size();
    p.run_until(t + 0.2);
    return std::make_pair(ground.radio.size() - g, sphere.radio.size() - s);
  };
  REQUIRE(exchange(0.5) == std::make_pair(std::size_t{1}, std::size_t{1}));
  REQUIRE(exchange(1.3) == std::make_pair(std::size_t{0}, std::size_t{0}));
  REQUIRE(exchange(2.1) == std::make_pair(std::size_t{1}, std::size_t{1}));
}

TEST_CASE("a gyro range fault clips one gyro at its range and flags it, the others read on", "[plant][faults]") {
  YAML::Node doc = YAML::LoadFile(kTable);
  doc["spheres"][0]["true_initial_state"]["rate"] = std::vector<double>{0.01, -0.02, -0.3};
  doc["spheres"][0]["faults"].push_back(fault("{type: gyro_saturation, axis: z, range: 0.1, at: 0.5, until: 1.0}"));
  YAML::Emitter e;
  e << doc;
  plant::Plant p(test::noise_free(plant::parse_plant_scenario(config::Node::load_string(e.c_str(), kTable))));
  Recorder r;
  p.hardware(1).set_listener(&r);
  p.run_until(1.5);
  REQUIRE(r.imu.size() >= 140);
  int clipped = 0;
  for (const hal::ImuSample& s : r.imu) {
    INFO("t = " << s.t_us << " us");
    // Torque-free and noise-free: the body rate stays near (0.01, -0.02, -0.3) rad/s (|ω| drifts
    // only through the products of inertia).
    REQUIRE(s.gyro[0] == Approx(0.01).margin(0.01));
    REQUIRE(s.gyro[1] == Approx(-0.02).margin(0.01));
    if (s.t_us >= 500000 && s.t_us < 1000000) {
      REQUIRE(s.gyro[2] == -0.1);           // clipped, with the reading's sign
      REQUIRE(s.gyro_saturated == 0x4);     // gyro z only
      ++clipped;
    } else {
      REQUIRE(s.gyro[2] == Approx(-0.3).margin(0.01));
      REQUIRE(s.gyro_saturated == 0);       // 0.3 rad/s is inside the flight gyros' ±50°/s
    }
  }
  REQUIRE(clipped == 50);  // 100 Hz over [0.5, 1.0)
}

TEST_CASE("a clock jump shifts every sensor stamp of its sphere from `at` for good", "[plant][faults]") {
  for (const double step : {2.5, -0.4}) {
    INFO("step " << step << " s");
    plant::Plant p(with_fault(fault("{type: clock_jump, step: " + std::to_string(step) + ", at: 0.5}")));
    Recorder r;
    p.hardware(1).set_listener(&r);
    const hal::TofFrame before = frame_now(p, r);
    p.run_until(0.6);
    const hal::TofFrame after = frame_now(p, r);
    p.run_until(1.0);
    // IMU samples every 10 ms, stamped with plant time until 0.5 s and step later after it.
    hal::Micros expected = 0;
    for (const hal::ImuSample& s : r.imu) {
      expected += 10000;
      const hal::Micros jump = expected >= 500000 ? static_cast<hal::Micros>(std::llround(step * 1e6)) : 0;
      REQUIRE(s.t_us == expected + jump);
    }
    REQUIRE(r.imu.size() == 100);
    // A flash's stamp: the tick it was taken at (the frames flash at once: the tick frame_now began).
    REQUIRE(before.flash_t_us < 500000);
    REQUIRE(after.flash_t_us - static_cast<hal::Micros>(std::llround(step * 1e6)) >= 600000);
    REQUIRE(after.flash_t_us - static_cast<hal::Micros>(std::llround(step * 1e6)) < 700000);
    REQUIRE(p.hardware(1).now_us() == 1000000);  // the flight computer's clock does not jump
  }
}

TEST_CASE("sensor faults name what is wrong with them", "[plant][faults]") {
  struct Case {
    const char* yaml;
    const char* says;
  };
  for (const Case& c : {Case{"{type: beacon_dead, beacon: 9}", "out of range"},
                        Case{"{type: face_dead, face: +w}", "no receiver face '+w'"},
                        Case{"{type: accel_bias_step, axis: q, step: 0.1}", "is not one of"},
                        Case{"{type: radio_loss, at: 5, until: 4}", "'until' must come after 'at'"},
                        Case{"{type: beacon_dead, beacon: 1, thruster: 2}", "unknown key 'thruster'"},
                        Case{"{type: gyro_saturation, axis: x, range: 2.0}", "out of range"},   // past the ±50°/s gyro
                        Case{"{type: gyro_saturation, axis: x, range: 0}", "out of range"},
                        Case{"{type: clock_jump, step: 0.0001}", "less than 1 ms"},
                        Case{"{type: clock_jump, step: -2, at: 1}", "before power-on"},
                        Case{"{type: clock_jump, step: 1, until: 4}", "unknown key 'until'"}}) {
    INFO(c.yaml);
    const auto e = test::expect_config_error([&] { with_fault(fault(c.yaml)); });
    REQUIRE(e.where().line > 0);
    REQUIRE_THAT(e.message(), Catch::Contains(c.says));
  }
}
