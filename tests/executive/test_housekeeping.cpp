// Housekeeping (B.3.6, Fig. 4-5) and the operational rules (4.2.4), flown in lockstep.
#include <cmath>

#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/executive/vehicle.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

TEST_CASE("power on, enable → station keeping, test, test done → velocity nulled, thrusters off", "[executive][housekeeping]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_hold.yaml")));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(2));
  REQUIRE(sum.completed);
  REQUIRE(sum.exit_code == 0);
  const auto& sp = sum.spheres.at(0);
  REQUIRE(sp.tests_completed == 1);
  REQUIRE(sp.velocity_nulled);
  REQUIRE_FALSE(sp.left_volume);
  // The test's target was (1.1, 1.0, 1.0) and it held it for several seconds before ending.
  REQUIRE(sp.final_position_error_m < 0.02);
  exec::Vehicle& v = s.vehicle(1);
  REQUIRE_FALSE(v.thrusters_enabled());
  REQUIRE(v.status().phase == exec::Phase::Idle);
  REQUIRE(s.plant().thrusters(1).valve_mask() == 0);

  const auto& rec = s.memory(1).records;
  REQUIRE(rec.size() > 100);
  // Phases in order: idle (powered, not enabled) → station keeping → test → nulling → idle.
  int phase = 0;
  double enable_time = -1, test_start = -1, nulling_start = -1, idle_after = -1;
  for (const auto& r : rec) {
    const bool sk = r.flags & exec::kFlagStationKeeping, running = r.flags & exec::kFlagTestRunning,
               done = r.flags & exec::kFlagTestDone, ctl = r.flags & exec::kFlagControlEnabled;
    if (phase == 0 && sk) { phase = 1; enable_time = r.time; }
    if (phase == 1 && running) { phase = 2; test_start = r.time; }
    if (phase == 2 && done) { phase = 3; nulling_start = r.time; }
    if (phase == 3 && !ctl) { phase = 4; idle_after = r.time; }
  }
  REQUIRE(phase == 4);
  REQUIRE(enable_time == Approx(1.0).margin(0.15));      // enable at 1 s (plus radio latency)
  REQUIRE(test_start == Approx(8.0).margin(0.15));       // begin_test at 8 s
  REQUIRE(nulling_start == Approx(8.0 + 15.0).margin(0.2));  // terminate_elapsed 15 s
  REQUIRE(idle_after > nulling_start + 2.0);               // terminate_hold_vel needs 2 s below 1 cm/s
  REQUIRE(idle_after < nulling_start + 10.0 + 0.2);        // … or the 10 s timeout
  // Station keeping held where the sphere was when enabled.
  for (const auto& r : rec)
    if ((r.flags & exec::kFlagStationKeeping) && r.time > 5.0)
      REQUIRE((Vec3(r.truth[0], r.truth[1], r.truth[2]) - Vec3(0.98, 1.02, 1.0)).norm() < 0.05);
  // After the test no thruster fires.
  for (const auto& r : rec)
    if (r.time > idle_after + 0.2)
      for (auto ms : r.on_ms) REQUIRE(ms == 0);
}

TEST_CASE("the same seed gives bit-identical telemetry", "[executive][lockstep][determinism]") {
  auto fly = [](std::uint64_t seed) {
    auto o = test::lockstep_options(test::data_table("exec_hold.yaml"));
    o.seed = seed;
    sim::Simulation s(o);
    s.run();
    return s.memory(1).records;
  };
  const auto a = fly(9), b = fly(9), c = fly(10);
  REQUIRE(a.size() == b.size());
  REQUIRE(a.size() > 100);
  auto same = [](const exec::TelemetryRecord& x, const exec::TelemetryRecord& y) {
    return x.time == y.time && x.flags == y.flags && x.maneuver == y.maneuver && x.estimate == y.estimate &&
           x.target == y.target && x.error == y.error && x.control == y.control && x.on_ms == y.on_ms &&
           x.truth == y.truth;
  };
  for (std::size_t i = 0; i < a.size(); ++i) REQUIRE(same(a[i], b[i]));
  bool differ = a.size() != c.size();
  for (std::size_t i = 0; !differ && i < a.size(); ++i) differ = !same(a[i], c[i]);
  REQUIRE(differ);
}

TEST_CASE("every telemetry row names its housekeeping phase, idle rows carry no stale maneuver or frozen clock",
          "[executive][housekeeping][telemetry]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_hold.yaml")));
  s.run();
  const auto& rec = s.memory(1).records;
  std::vector<exec::Phase> order;
  for (const auto& r : rec) {
    if (order.empty() || order.back() != r.phase) order.push_back(r.phase);
    switch (r.phase) {
      case exec::Phase::Test:
        REQUIRE(r.test == 1);
        REQUIRE(r.maneuver == 1);
        break;
      case exec::Phase::NullingVelocity:  // still test 1, but in no maneuver of the table
        REQUIRE(r.test == 1);
        REQUIRE(r.maneuver == 0);
        REQUIRE((r.flags & exec::kFlagTestDone));
        break;
      case exec::Phase::StationKeeping:
      case exec::Phase::Idle:
      case exec::Phase::Off:
        REQUIRE(r.test == 0);
        REQUIRE(r.maneuver == 0);
        break;
    }
    if (r.phase == exec::Phase::Idle) {
      REQUIRE(r.test_time == 0.0);
      REQUIRE(r.maneuver_time == 0.0);
    }
  }
  const std::vector<exec::Phase> expected = {exec::Phase::Idle, exec::Phase::StationKeeping, exec::Phase::Test,
                                             exec::Phase::NullingVelocity, exec::Phase::Idle};
  REQUIRE(order == expected);
  REQUIRE(std::string(exec::phase_name(exec::Phase::NullingVelocity)) == "nulling_velocity");
  REQUIRE(exec::CsvSink::header().find(",maneuver,phase,") != std::string::npos);
}

TEST_CASE("lockstep summaries give each task's measured CPU time and no lateness figures", "[executive][lockstep][timing]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_hold.yaml")));
  const sim::SimSummary sum = s.run();
  const auto j = sim::to_json(sum);
  REQUIRE(j["run"]["timing_clock"] == "thread_cpu");
  for (const char* task : {"propulsion", "pads", "control", "background"}) {
    INFO(task);
    const auto& t = j["spheres"][0]["timing"][task];
    REQUIRE(t["jobs"].get<std::uint64_t>() > 0);
    // Run times are sampled by count (one in 128 control jobs, one in 4096 propulsion ticks, one in
    // 512 of the others, the first always).
    const auto jobs = t["jobs"].get<std::uint64_t>(), measured = t["run_measured_jobs"].get<std::uint64_t>();
    if (std::string(task) == "control") REQUIRE(measured == (jobs + 127) / 128);
    else if (std::string(task) == "propulsion") REQUIRE(measured == (jobs + 4095) / 4096);
    else REQUIRE(measured == (jobs + 511) / 512);
    // Virtual time has no lateness and no overruns: absent, not zeros that look measured.
    REQUIRE_FALSE(t.contains("lateness_p99_us"));
    REQUIRE_FALSE(t.contains("overruns"));
    REQUIRE(t["run_min_us"].get<double>() > 0.0);
    REQUIRE(t["run_avg_us"].get<double>() >= t["run_min_us"].get<double>());
    REQUIRE(t["run_max_us"].get<double>() >= t["run_avg_us"].get<double>());
  }
  // (No comparison of one task's figure with another's: with a few samples each, a propagation and
  // a propulsion tick both cost about one clock read, 1.5-3 µs here, and which is larger is the
  // host's noise. A PADS average below the propulsion one, 1.84 against 2.08 µs, once failed CI.
  // Which part the time goes to is tested from the profile's deterministic read counts,
  // tests/executive/test_cpu_profile.cpp; its size is bench speed's.)
}
