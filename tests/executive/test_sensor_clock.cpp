// The sensor clock watch (exec::SensorClock): a jump of the clock that stamps sensor data is taken
// out to the microsecond, while what only looks like one — a stall of the flight software, lost
// samples, late delivery — is left alone. Then in flight: example 1 with its sensor clock jumping
// by ±2 s flies exactly as without the fault (the same telemetry, value for value).
#include <cstdint>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "../support/temp_file.hpp"
#include "scenario_support.hpp"
#include "simulation.hpp"
#include "spheres/executive/sensor_clock.hpp"

using namespace spheres;
using exec::SensorClock;

namespace {
constexpr hal::Micros kPeriod = 10000;  // IMU samples at 100 Hz
}

TEST_CASE("sensor clock: a jump forward or back is taken out whole, keeping the samples' interval", "[executive][sensor_clock]") {
  for (const hal::Micros jump : {hal::Micros{2000000}, hal::Micros{-1500000}, hal::Micros{150000}}) {
    INFO("jump " << jump << " us");
    SensorClock c;
    hal::Micros now = 5000;  // the stamps run 3 ms behind the flight clock (any constant skew)
    for (int k = 0; k < 50; ++k, now += kPeriod) REQUIRE(c.imu(now - 3000, now) == now - 3000);
    for (int k = 0; k < 50; ++k, now += kPeriod) REQUIRE(c.imu(now - 3000 + jump, now) == now - 3000);
    REQUIRE(c.jumps() == 1);
    REQUIRE(c.correction_us() == jump);
    // The other sensors' stamps are corrected the same way and accepted.
    hal::Micros out = 0;
    REQUIRE(c.other(now - 40000 + jump, now, 1000000, out));
    REQUIRE(out == now - 40000);
    REQUIRE(c.rejected() == 0);
  }
}

TEST_CASE("sensor clock: stalls, lost samples and late bursts are no jump", "[executive][sensor_clock]") {
  SensorClock c;
  hal::Micros now = 0, stamp = 0;
  auto sample = [&](hal::Micros deliver_at) { return c.imu(stamp, deliver_at); };
  for (int k = 0; k < 20; ++k, stamp += kPeriod, now += kPeriod) REQUIRE(sample(now) == stamp);
  // The flight software stalls 400 ms: 40 samples arrive at once, late, their cadence intact.
  now += 400000;
  for (int k = 0; k < 40; ++k, stamp += kPeriod) REQUIRE(sample(now) == stamp);
  // 1.5 s of samples lost on the way (the stamps and the flight clock both move on 1.5 s).
  stamp += 1500000;
  now = stamp;
  for (int k = 0; k < 20; ++k, stamp += kPeriod, now += kPeriod) REQUIRE(sample(now) == stamp);
  REQUIRE(c.jumps() == 0);
  REQUIRE(c.correction_us() == 0);
}

TEST_CASE("sensor clock: an event stamped where no sample could be is dropped and counted", "[executive][sensor_clock]") {
  SensorClock c;
  hal::Micros out = 0;
  REQUIRE(c.other(123, 7, 1000000, out));  // before the first IMU sample nothing can be judged
  REQUIRE(out == 123);
  hal::Micros now = 0;
  for (int k = 0; k < 10; ++k, now += kPeriod) c.imu(now, now);
  REQUIRE(c.other(now - 900000, now, 1000000, out));   // a frame 0.9 s old: allowed
  REQUIRE(!c.other(now + 500000, now, 1000000, out));  // from the future: a jump not yet seen
  REQUIRE(!c.other(now - 3000000, now, 1000000, out)); // older than it can be
  REQUIRE(c.rejected() == 2);
}

namespace {

std::vector<exec::TelemetryRecord> fly_example1(const YAML::Node* fault, sim::SimSummary& summary) {
  YAML::Node doc = YAML::LoadFile(test::config_table("example1_waypoints.yaml"));
  if (fault) doc["spheres"][0]["faults"].push_back(*fault);
  YAML::Emitter e;
  e << doc;
  test::TempFile table("clock_jump.yaml", e.c_str());
  sim::Simulation s(test::lockstep_options(table.path()));
  summary = s.run();
  return s.memory(1).records;
}

}  // namespace

TEST_CASE("in flight: a sensor clock jumping ±2 s changes nothing the sphere does", "[executive][sensor_clock]") {
  sim::SimSummary nominal;
  const std::vector<exec::TelemetryRecord> base = fly_example1(nullptr, nominal);
  REQUIRE(nominal.exit_code == 0);
  REQUIRE(nominal.spheres[0].clock_jumps == 0);
  for (const double step : {2.0, -2.0}) {
    INFO("step " << step << " s at 20 s");
    YAML::Node f = YAML::Load("{type: clock_jump, at: 20.0}");
    f["step"] = step;
    sim::SimSummary r;
    const std::vector<exec::TelemetryRecord> got = fly_example1(&f, r);
    REQUIRE(r.exit_code == 0);
    REQUIRE(r.spheres[0].clock_jumps == 1);
    REQUIRE(r.spheres[0].clock_correction_s == Approx(step).margin(1e-9));
    REQUIRE(r.spheres[0].clock_rejected == 0);
    REQUIRE(got.size() == base.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      INFO("record " << i << " at t = " << base[i].time);
      REQUIRE(got[i].time == base[i].time);
      REQUIRE(got[i].estimate == base[i].estimate);
      REQUIRE(got[i].on_ms == base[i].on_ms);
    }
  }
}
