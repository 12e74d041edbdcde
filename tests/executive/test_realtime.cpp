// Real-time scheduler under injected stalls (docs/DESIGN.md §3): 20 ms stalls in the
// control and PADS tasks are counted as overruns, the higher-priority propulsion task keeps the
// commanded on-times meanwhile (checked against the valve time stamps the plant logged), and the
// test still completes. This runs in real time (≈ 12 s).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

void spin_for_ms(int ms) {  // a compute-bound stall: the thread keeps the CPU
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (std::chrono::steady_clock::now() < end) {
  }
}

// Milliseconds thruster `j` (0-based) was open in [t0, t1) according to the valve log.
int open_ms(const std::vector<plant::ValveSwitch>& log, int j, hal::Millis t0, hal::Millis t1) {
  int total = 0;
  bool open = false;
  hal::Millis since = 0;
  for (const auto& sw : log) {
    const bool now_open = (sw.mask >> j) & 1U;
    if (now_open && !open) since = sw.applied_ms;
    if (!now_open && open) total += static_cast<int>(std::max<hal::Millis>(0, std::min(sw.applied_ms, t1) - std::max(since, t0)));
    open = now_open;
  }
  if (open) total += static_cast<int>(std::max<hal::Millis>(0, t1 - std::max(since, t0)));
  return total;
}

}  // namespace

TEST_CASE("20 ms stalls in control and PADS: overruns counted, on-times kept, test completes", "[executive][realtime][stress]") {
  auto o = test::lockstep_options(test::data_table("exec_rt.yaml"));
  o.realtime = true;
  int control_jobs = 0, pads_jobs = 0, control_stalls = 0, pads_stalls = 0;
  o.job_hook = [&](exec::TaskId id, int) {
    if (id == exec::TaskId::Control && ++control_jobs % 7 == 0) {
      ++control_stalls;
      spin_for_ms(20);
    }
    if (id == exec::TaskId::Pads && ++pads_jobs % 50 == 0) {
      ++pads_stalls;
      spin_for_ms(20);
    }
  };
  sim::Simulation s(o);
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(2));
  REQUIRE(sum.completed);
  REQUIRE(sum.scheduler == "realtime");
  const auto& timing = sum.spheres.at(0).timing;
  auto task = [&](const char* name) {
    return *std::find_if(timing.begin(), timing.end(), [&](const sim::TaskTiming& t) { return t.task == name; });
  };
  REQUIRE(control_stalls > 5);
  REQUIRE(pads_stalls > 5);
  // Every injected stall is an overrun (the host may add a few of its own).
  REQUIRE(task("control").overruns >= static_cast<std::uint64_t>(control_stalls));
  REQUIRE(task("pads").overruns >= static_cast<std::uint64_t>(pads_stalls));
  REQUIRE(task("propulsion").jobs > 5000);
  // The telemetry carries the same counts (the last record has them all).
  const auto& last = s.memory(1).records.back();
  REQUIRE(last.overruns[1] <= task("pads").overruns);
  REQUIRE(last.overruns[1] + 2 >= static_cast<std::uint64_t>(pads_stalls));
  REQUIRE(last.overruns[2] + 2 >= static_cast<std::uint64_t>(control_stalls));

  // On-time error per commanded pulse: valve open time within each command's window vs command.
  const auto log = s.plant().valve_log(1);
  const auto& rec = s.memory(1).records;
  std::vector<int> errors;
  for (std::size_t i = 0; i + 1 < rec.size(); ++i) {
    const hal::Millis t0 = rec[i].command_ms, t1 = rec[i + 1].command_ms;
    if (!(rec[i].flags & exec::kFlagThrustersEnabled) || t1 <= t0) continue;
    for (int j = 0; j < 12; ++j) {
      const int want = std::min<int>(rec[i].on_ms[static_cast<std::size_t>(j)], static_cast<int>(t1 - t0));
      if (want == 0 && open_ms(log, j, t0, t1) == 0) continue;
      errors.push_back(std::abs(open_ms(log, j, t0, t1) - want));
    }
  }
  REQUIRE(errors.size() > 50);
  std::sort(errors.begin(), errors.end());
  const int p99 = errors[static_cast<std::size_t>(0.99 * static_cast<double>(errors.size() - 1))];
  INFO(errors.size() << " pulses, p99 on-time error " << p99 << " ms, max " << errors.back() << " ms");
  REQUIRE(p99 <= 1);
}

TEST_CASE("an overrunning control job skips to its next period: no burst of catch-up jobs afterwards",
          "[executive][realtime][stress]") {
  // Control runs at 10 Hz (100 ms) with a 10 ms budget (the priority table): a
  // 30 ms stall is one overrun that still ends inside its period; a 250 ms stall lets two
  // releases pass, which are counted as skipped, not run back to back.
  auto o = test::lockstep_options(test::data_table("exec_rt.yaml"));
  o.realtime = true;
  int jobs = 0;
  std::vector<std::chrono::steady_clock::time_point> starts;
  starts.reserve(4096);
  o.job_hook = [&](exec::TaskId id, int sphere) {
    if (id != exec::TaskId::Control || sphere != 1) return;
    starts.push_back(std::chrono::steady_clock::now());
    ++jobs;
    if (jobs == 20) spin_for_ms(30);
    if (jobs == 40) spin_for_ms(250);
  };
  sim::Simulation s(o);
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(2));
  REQUIRE(sum.completed);
  const auto& timing = sum.spheres.at(0).timing;
  const auto control = *std::find_if(timing.begin(), timing.end(), [](const sim::TaskTiming& t) { return t.task == "control"; });
  REQUIRE(jobs > 45);
  REQUIRE(control.overruns >= 2);           // the two stalls (the host may add its own)
  REQUIRE(control.skipped_periods >= 2);    // the 250 ms stall passed releases 41 and 42 …
  REQUIRE(control.skipped_periods <= 4);    // … and they were not made up later
  // No two control jobs start less than half a period apart: nothing was run to catch up.
  for (std::size_t k = 1; k < starts.size(); ++k) {
    const double gap_ms = std::chrono::duration<double, std::milli>(starts[k] - starts[k - 1]).count();
    INFO("job " << k << " started " << gap_ms << " ms after the previous one");
    REQUIRE(gap_ms > 50.0);
  }
  // The job after the long stall starts on the period grid, within one period of the stall's end.
  const double after = std::chrono::duration<double, std::milli>(starts[40] - starts[39]).count();
  REQUIRE(after > 250.0);
  REQUIRE(after < 400.0);
  const nlohmann::json j = sim::to_json(sum);
  REQUIRE(j["spheres"][0]["timing"]["control"]["skipped_periods"].get<std::uint64_t>() == control.skipped_periods);
}

TEST_CASE("40 ms propulsion stalls while valves are open: the valve driver ends every pulse on time",
          "[executive][realtime][stress]") {
  // A late tick must not hold a valve open. Propulsion jobs of sphere 1 stall for
  // 40 ms (a host stall as the flight software sees it, after the job read its clock): every 300th
  // one, which falls anywhere in a pulse, and the first one after every third control job, which
  // is the tick that takes the new on-times and opens the valves late. The plant keeps real time
  // meanwhile; each valve's close timer ends its pulse at the commanded ms, and a pulse opened late
  // keeps its whole on-time.
  auto o = test::lockstep_options(test::data_table("exec_rt.yaml"));
  o.realtime = true;
  int jobs = 0, stalls = 0, controls = 0;
  std::atomic<bool> stall_next{false};  // set by the control thread, taken by the propulsion thread
  o.job_hook = [&](exec::TaskId id, int sphere) {
    if (sphere != 1) return;
    if (id == exec::TaskId::Control && ++controls % 3 == 0) stall_next.store(true);
    if (id != exec::TaskId::Propulsion) return;
    if (stall_next.exchange(false) || ++jobs % 300 == 0) {
      ++stalls;
      spin_for_ms(40);
    }
  };
  sim::Simulation s(o);
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(2));
  REQUIRE(sum.completed);
  REQUIRE(stalls > 10);
  const plant::ValveTiming& vt = s.plant().valve_timing(1);
  INFO(vt.pulses << " pulses, " << vt.timer_closes << " ended by their timers");
  REQUIRE(vt.pulses > 20);
  REQUIRE(vt.timer_closes > 0);       // stalls did fall inside pulses …
  REQUIRE(vt.max_overstay_ms <= 1);   // … and no valve stayed open past its close
  REQUIRE(vt.on_time_error_percentile_ms(99) <= 1.0);
  // Each stall let about 40 ticks pass: skipped, counted in the summary and the telemetry.
  const auto& timing = sum.spheres.at(0).timing;
  const auto prop = *std::find_if(timing.begin(), timing.end(), [](const sim::TaskTiming& t) { return t.task == "propulsion"; });
  REQUIRE(prop.overruns >= static_cast<std::uint64_t>(stalls));
  REQUIRE(prop.skipped_periods >= static_cast<std::uint64_t>(stalls) * 35);
  const auto& last = s.memory(1).records.back();
  REQUIRE(last.skipped[0] >= static_cast<std::uint64_t>(stalls - 2) * 35);
  REQUIRE(last.skipped[0] <= prop.skipped_periods);
  // summary.json carries the valve driver's figures and the late-tick rate.
  const nlohmann::json j = sim::to_json(sum);
  REQUIRE(j["spheres"][0]["valves"]["pulses"].get<std::uint64_t>() == vt.pulses);
  REQUIRE(j["spheres"][0]["valves"]["overstay_max_ms"].get<double>() == static_cast<double>(vt.max_overstay_ms));
  // The late-tick rate is exported as the scheduler measured it.
  REQUIRE(j["spheres"][0]["timing"]["propulsion"]["late_1ms_pct"].get<double>() ==
          Approx(s.vehicle(1).timing(exec::TaskId::Propulsion).late_percent(1000.0)));
  REQUIRE(j["run"]["realtime"]["major_faults_after_start"].get<std::int64_t>() >= 0);
}

TEST_CASE("an exception in a flight thread ends the real-time run with that error, every thread joined", "[executive][realtime]") {
  // An exception escaping a scheduler thread used to call std::terminate (exit
  // 134). It now stops every thread and comes back from run() as the summary's error.
  for (const exec::TaskId task : {exec::TaskId::Propulsion, exec::TaskId::Control, exec::TaskId::Background}) {
    INFO(exec::task_name(task));
    auto o = test::lockstep_options(test::data_table("exec_rt.yaml"));
    o.realtime = true;
    std::atomic<int> jobs{0};
    o.job_hook = [&](exec::TaskId id, int) {
      if (id == task && ++jobs == 5) throw std::runtime_error(std::string("module failed in ") + exec::task_name(id));
    };
    sim::Simulation s(o);
    const auto t0 = std::chrono::steady_clock::now();
    const sim::SimSummary sum = s.run();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE(sum.error == std::string("module failed in ") + exec::task_name(task));
    REQUIRE(sum.exit_code == sim::kExitError);
    REQUIRE_FALSE(sum.completed);
    REQUIRE(wall < 5.0);  // stopped at once, not at the table's 30 s limit
    const nlohmann::json j = sim::to_json(sum);
    REQUIRE(j["run"]["error"] == sum.error);
    REQUIRE(j["run"]["exit_code"] == 2);
  }
}
