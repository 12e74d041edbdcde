// Quiet spans (LockstepScheduler::skip_quiet, Plant::quiet_ms / step_quiet, World::coast): the
// milliseconds in which nothing happens are flown in one call. The claim is that this changes
// nothing a user can see, so every table here is flown twice — every millisecond stepped, and with
// quiet spans — and every telemetry file must come out the same, byte for byte, with the same
// summary figures (only the wall-clock and CPU-time ones may differ).
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "scenario_support.hpp"
#include "spheres/executive/lockstep_scheduler.hpp"

namespace fs = std::filesystem;
using namespace spheres;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

struct Flown {
  sim::SimSummary summary;
  std::vector<std::pair<std::string, std::string>> files;  // name, bytes
};

Flown fly(const std::string& table, bool quiet_spans, const std::vector<std::string>& sets, const fs::path& out) {
  sim::SimOptions o;
  o.table = table;
  o.out_dir = out.string();
  o.quiet_spans = quiet_spans;
  for (const auto& s : sets) o.overrides.push_back(config::parse_override(s));
  Flown f;
  {
    sim::Simulation s(o);
    f.summary = s.run();
  }
  REQUIRE(f.summary.error.empty());
  for (const auto& p : f.summary.telemetry_files) f.files.emplace_back(fs::path(p).filename().string(), slurp(p));
  return f;
}

// The summary as JSON without what depends on the host: wall time, speed, CPU times of jobs, the
// quiet spans themselves and the folder the files went to.
nlohmann::json comparable(const sim::SimSummary& s) {
  nlohmann::json j = sim::to_json(s);
  for (const char* k : {"wall_seconds", "speedup", "quiet_spans"}) j["run"].erase(k);
  j.erase("telemetry_files");
  for (auto& sp : j["spheres"])
    for (auto& [task, t] : sp["timing"].items())
      for (auto it = t.begin(); it != t.end();)
        it = it.key().rfind("run_", 0) == 0 ? t.erase(it) : std::next(it);
  return j;
}

void same_both_ways(const std::string& table, const std::vector<std::string>& sets = {}) {
  const fs::path dir = fs::temp_directory_path() / ("spheres-quiet-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const Flown every = fly(table, false, sets, dir / "every");
  const Flown quiet = fly(table, true, sets, dir / "quiet");
  fs::remove_all(dir);
  INFO(table);
  CHECK(every.summary.quiet_ms == 0);
  CHECK(every.summary.busy_ms == 0);
  CHECK(quiet.summary.quiet_ms > 0);  // the case is one that has quiet spans to fly
  // Every table here thrusts: some of its pulses' milliseconds are busy spans (valves open).
  CHECK(quiet.summary.busy_ms > 0);
  CHECK(quiet.summary.sim_seconds == every.summary.sim_seconds);
  REQUIRE(quiet.files.size() == every.files.size());
  REQUIRE(!every.files.empty());
  for (std::size_t i = 0; i < every.files.size(); ++i) {
    INFO(every.files[i].first);
    CHECK(quiet.files[i].first == every.files[i].first);
    CHECK(quiet.files[i].second.size() == every.files[i].second.size());
    CHECK((quiet.files[i].second == every.files[i].second));
  }
  CHECK(comparable(quiet.summary).dump(1) == comparable(every.summary).dump(1));
}

}  // namespace

TEST_CASE("quiet spans: the shipped examples fly to the same bytes as every millisecond stepped", "[executive][quiet_spans]") {
  SECTION("example 1, one sphere") { same_both_ways(test::config_table("example1_waypoints.yaml")); }
  SECTION("example 2, two spheres") { same_both_ways(test::config_table("example2_formation.yaml")); }
  SECTION("example 3, three spheres, terminations") { same_both_ways(test::config_table("example3_triangle.yaml")); }
  SECTION("example 1 on the lab table (ODE has every body; the wall test runs every millisecond)") {
    same_both_ways(test::config_table("example1_waypoints_lab.yaml"));
  }
}

TEST_CASE("quiet spans: faults that act inside a span end it at their time", "[executive][quiet_spans]") {
  const std::string t = test::config_table("example1_waypoints.yaml");
  // A stuck-open valve at a time the flight software did not command anything: only the thruster
  // bank's own fault time (ThrusterBank::quiet_until) can end the span there.
  SECTION("thruster stuck open at 20.0037 s") {
    same_both_ways(t, {"spheres[0].faults=[{type: stuck_open, thruster: 3, at: 20.0037}]"});
  }
  SECTION("thruster stuck closed, weak thruster") {
    same_both_ways(t, {"spheres[0].faults=[{type: stuck_closed, thruster: 9, at: 10.0}, {type: weak, thruster: 1, factor: 0.5, at: 10.0}]"});
  }
  SECTION("radio lost for 10 s, beacon dead, clock jump") {
    same_both_ways(t, {"spheres[0].faults=[{type: radio_loss, at: 12.0, until: 22.0}, {type: beacon_dead, beacon: 2, at: 10.0}, "
                       "{type: clock_jump, step: 2.0, at: 20.0}]"});
  }
  SECTION("gyro range and bias steps") {
    same_both_ways(t, {"spheres[0].faults=[{type: gyro_saturation, axis: z, range: 0.05, at: 10.0}, "
                       "{type: accel_bias_step, axis: x, step: 0.005, at: 15.0}]"});
  }
}

TEST_CASE("quiet spans: the volume rule, power and a spin keep their bytes", "[executive][quiet_spans]") {
  SECTION("leaving the volume") { same_both_ways(test::data_table("exec_leave.yaml")); }
  SECTION("power off and on") { same_both_ways(test::data_table("exec_power.yaml")); }
  SECTION("a gyro saturated by a spin") { same_both_ways(test::data_table("exec_saturated.yaml")); }
}

namespace {

// A hardware that is always quiet, and a vehicle whose propulsion is idle unless told: what the
// lockstep itself decides.
struct QuietHardware final : hal::SteppedHardware {
  hal::Millis now = 0;
  int steps = 0, spans = 0;
  hal::Millis quiet_limit = 1000000;
  hal::Millis now_ms() const override { return now; }
  void step_1ms() override {
    ++now;
    ++steps;
  }
  hal::Millis quiet_ms() const override { return quiet_limit; }
  void step_quiet(hal::Millis n) override {
    now += n;
    ++spans;
  }
};

struct IdleVehicle final : exec::VehicleTasks {
  std::vector<hal::Millis> control, background, propulsion;
  hal::Millis idle_counted = 0, busy_until = -1;
  std::array<exec::TimingStats, exec::kTaskCount> stats;
  int sphere_id() const override { return 1; }
  void propulsion_task(hal::Millis t) override { propulsion.push_back(t); }
  bool propulsion_idle() const override { return propulsion.empty() || propulsion.back() >= busy_until; }
  void count_idle_ticks(hal::Millis n, hal::Millis) override { idle_counted += n; }
  bool pads_has_work() const override { return false; }
  void pads_task(hal::Millis) override {}
  int control_period_ms() const override { return 100; }
  void control_task(hal::Millis t) override { control.push_back(t); }
  void background_task(hal::Millis t) override { background.push_back(t); }
  exec::TimingStats& timing(exec::TaskId id) override { return stats[static_cast<std::size_t>(id)]; }
};

}  // namespace

TEST_CASE("the lockstep's quiet spans skip only milliseconds without a job, and count them", "[executive][lockstep][quiet_spans]") {
  QuietHardware hw;
  IdleVehicle v;
  v.busy_until = 333;  // propulsion works every ms until 333 (a pulse): no span before it
  exec::LockstepScheduler ls(hw, {&v});
  std::vector<hal::Millis> after;
  ls.set_after_tick([&](hal::Millis t) { after.push_back(t); });
  const hal::Millis ran = ls.run(1000, nullptr);
  CHECK(ran == 1000);
  CHECK(hw.now == 1000);
  // Every control job at its period (the first at the first ms; then drift-free from 0: 100,
  // 200, …), every background job at its 10 ms, as without spans.
  std::vector<hal::Millis> want_control{1}, want_bg;
  for (hal::Millis t = 100; t <= 1000; t += 100) want_control.push_back(t);
  for (hal::Millis t = 10; t <= 1000; t += 10) want_bg.push_back(t);
  CHECK(v.control == want_control);
  CHECK(v.background == want_bg);
  // The pulse's milliseconds all stepped; afterwards one ms per job and a span between.
  for (hal::Millis t = 1; t <= 333; ++t) CHECK(std::find(v.propulsion.begin(), v.propulsion.end(), t) != v.propulsion.end());
  CHECK(static_cast<hal::Millis>(v.propulsion.size()) + v.idle_counted == 1000);
  CHECK(v.timing(exec::TaskId::Propulsion).samples() == 1000);
  CHECK(hw.steps == static_cast<int>(v.propulsion.size()));
  CHECK(hw.spans == static_cast<int>(ls.quiet_spans_run()));
  CHECK(ls.quiet_ms_run() == v.idle_counted);
  CHECK(hw.steps < 334 + 2 * 67 + 10);  // after the pulse: the jobs' milliseconds, not every one
  CHECK(after.back() == 1000);
  CHECK(std::is_sorted(after.begin(), after.end()));

  // Off: every millisecond stepped.
  QuietHardware hw2;
  IdleVehicle v2;
  exec::LockstepScheduler off(hw2, {&v2});
  off.set_quiet_spans(false);
  off.run(500, nullptr);
  CHECK(hw2.steps == 500);
  CHECK(hw2.spans == 0);
  CHECK(v2.propulsion.size() == 500);

  // The hardware's bound is kept: a hardware quiet for 2 ms at a time.
  QuietHardware hw3;
  hw3.quiet_limit = 2;
  IdleVehicle v3;
  exec::LockstepScheduler three(hw3, {&v3});
  three.run(300, nullptr);
  CHECK(hw3.now == 300);
  CHECK(three.quiet_ms_run() > 0);  // spans were flown, each within the hardware's 2 ms
  CHECK(three.quiet_ms_run() <= 2 * static_cast<hal::Millis>(three.quiet_spans_run()));
}
