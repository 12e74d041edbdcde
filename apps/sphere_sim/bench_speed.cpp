// `sphere_sim bench speed [--repeat N] [--json]`: the lockstep's speed on the jobs users time it
// by — example 3 (three spheres), a three-sphere and a one-sphere 500 s hold, example 2 (two
// spheres) — and the plant alone with three spheres, each against its target; for each flight the
// whole process's time (loading the table, flying, writing the files) against the flight's own,
// both in this process and as a `sphere_sim run` of its own (spawn to exit: starting and loading
// the program's libraries too);
// and, from one more run with the lockstep's per-task clocks on (exec::CpuProfile), where the
// flight's time goes: plant, propulsion, PADS, control, mixing, telemetry, background, harness.
// A regression shows as a part that grew. Telemetry is written as `sphere_sim run` writes it,
// into a private temporary folder removed afterwards.
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "bench_plant.hpp"
#include "child_process.hpp"
#include "command.hpp"
#include "hold_table.hpp"
#include "scratch_folder.hpp"
#include "simulation.hpp"
#include "spheres/config/paths.hpp"

namespace spheres::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// What one read of the profile's clock costs here [ns]: the fastest of a few batches (a batch
// the host interrupted is slower, never faster).
double clock_read_ns() {
  double best = 1e9;
  for (int batch = 0; batch < 5; ++batch) {
    constexpr int kReads = 20000;
    volatile std::int64_t last = 0;  // each read is used, so none is optimised away
    const std::int64_t t0 = exec::CpuProfile::now_ns();
    for (int i = 0; i < kReads; ++i) last = exec::CpuProfile::now_ns();
    best = std::min(best, static_cast<double>(last - t0) / kReads);
  }
  return best;
}

struct Job {
  std::string name;
  std::string table;  ///< a maneuver table; empty: the plant alone
  int spheres = 3;
  double target = 0.0;  ///< real-time factor to reach
};

struct Timed {
  sim::SimSummary summary;
  double load_s = 0.0, flight_s = 0.0, finish_s = 0.0;  // construction; run()'s flight; the rest
  double process_s() const { return load_s + flight_s + finish_s; }
};

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

Timed fly(const std::string& table, const std::string& out, exec::CpuProfile* profile) {
  sim::SimOptions o;
  o.table = table;
  o.out_dir = out;
  o.profile = profile;
  Timed r;
  const auto t0 = Clock::now();
  auto s = std::make_unique<sim::Simulation>(o);
  r.load_s = since(t0);
  const auto t1 = Clock::now();
  r.summary = s->run();
  s.reset();  // closes the files and releases the folder: part of the process's time
  r.flight_s = r.summary.wall_seconds;
  r.finish_s = std::max(0.0, since(t1) - r.flight_s);
  if (!r.summary.error.empty()) throw std::runtime_error(table + ": the run stopped: " + r.summary.error);
  return r;
}

// The whole `sphere_sim run TABLE` as a user starts it: this program spawned with `run`, from the
// spawn to its exit (starting, loading its libraries and the table, flying, writing, exiting),
// against the flight's own wall time from its summary.json. A hold's tests never end, so it exits
// 1 (the summary says why); any other status, or no summary, is an error.
struct Spawned {
  double process_s = 0.0, flight_s = 0.0;
};
Spawned spawn_run(const std::string& table, const std::string& out) {
  const std::string self = self_exe();
  const std::vector<std::string> argv = {self, "run", table, "--out", out, "--quiet"};
  const auto t0 = Clock::now();
  ChildProcess p(argv, "");
  const int status = p.wait(600.0);
  Spawned r;
  r.process_s = since(t0);
  std::ifstream f(out + "/summary.json");
  if ((status != 0 && status != 1) || !f)
    throw std::runtime_error(fmt::format("`{} run {} --out {} --quiet` exited {}{}", self, table, out, status,
                                         f ? "" : " and wrote no summary.json"));
  r.flight_s = nlohmann::json::parse(f).at("run").at("wall_seconds").get<double>();
  return r;
}

struct SpeedOptions {
  int repeat = 3;
  bool json = false;
};

int bench_speed(const SpeedOptions& o) {
  const ScratchFolder scratch("spheres-speed-");
  const std::string& dir = scratch.path();
  auto write_hold = [&](int n) {
    const std::string path = fmt::format("{}/hold{}.yaml", dir, n);
    std::ofstream f(path);
    f << hold_table(n, 500.0);
    if (!f.flush()) throw std::runtime_error("cannot write " + path);
    return path;
  };
  const std::vector<Job> jobs = {
      {"example 3, three spheres", config::resolve("tests", "example3_triangle"), 3, 2000.0},
      {"hold 500 s, three spheres", write_hold(3), 3, 2000.0},
      {"example 2, two spheres", config::resolve("tests", "example2_formation"), 2, 3000.0},
      {"hold 500 s, one sphere", write_hold(1), 1, 5000.0},
      {"plant alone, three spheres", "", 3, 3000.0},
  };

  nlohmann::json rows = nlohmann::json::array();
  bool all_met = true;
  for (const Job& job : jobs) {
    nlohmann::json row = {{"job", job.name}, {"spheres", job.spheres}, {"target", job.target}};
    if (job.table.empty()) {
      const double speedup = plant_speedup(job.spheres, 500.0);
      row["sim_seconds"] = 500.0;
      row["speedup"] = speedup;
    } else {
      // Speed: the best of `repeat` plain runs (the host steals the CPU now and then, MACHINE.md).
      Timed best;
      std::vector<double> all;
      // Each run writes into a new folder, as a first run would: clearing the last run's files (the
      // folder's reuse) is not this run's work, and was 10 % of a load here.
      auto out = [&dir](int k) {
        const std::string d = fmt::format("{}/run{}", dir, k);
        std::error_code ec;
        fs::remove_all(d, ec);
        return d;
      };
      for (int k = 0; k < o.repeat; ++k) {
        Timed t = fly(job.table, out(k % 2), nullptr);
        all.push_back(t.summary.speedup);
        if (k == 0 || t.flight_s < best.flight_s) best = t;
      }
      // Where the time goes: one more run with every job timed.
      exec::CpuProfile profile;
      const Timed p = fly(job.table, out(o.repeat % 2), &profile);
      nlohmann::json parts = nlohmann::json::object();
      std::int64_t accounted = 0;
      for (int i = 0; i < exec::kProfileParts; ++i)
        if (static_cast<exec::ProfilePart>(i) != exec::ProfilePart::Harness) accounted += profile.ns[static_cast<std::size_t>(i)];
      profile.ns[static_cast<std::size_t>(exec::ProfilePart::Harness)] = profile.total_ns - accounted;
      // The clock reads the profile itself made come out of the part each fell in (cpu_profile.hpp).
      const double read_ns = clock_read_ns();
      for (int i = 0; i < exec::kProfileParts; ++i) {
        const auto k = static_cast<std::size_t>(i);
        const std::uint64_t n = static_cast<exec::ProfilePart>(i) == exec::ProfilePart::Harness ? profile.harness_reads : profile.reads[k];
        profile.ns[k] -= static_cast<std::int64_t>(read_ns * static_cast<double>(n));
      }
      const double sim_s = p.summary.sim_seconds;
      const double profiler_ns = read_ns * static_cast<double>(profile.total_reads());
      row["profiler"] = {{"us_per_sim_second", profiler_ns / 1e3 / sim_s},
                         {"share", profiler_ns / std::max<double>(1.0, static_cast<double>(profile.total_ns))},
                         {"clock_read_ns", read_ns}};
      for (int i = 0; i < exec::kProfileParts; ++i) {
        const auto part = static_cast<exec::ProfilePart>(i);
        const double ns = static_cast<double>(profile.part(part));
        parts[exec::profile_part_name(part)] = {{"us_per_sim_second", ns / 1e3 / sim_s},
                                                {"share", ns / std::max<double>(1.0, static_cast<double>(profile.total_ns))}};
      }
      row["sim_seconds"] = best.summary.sim_seconds;
      row["speedup"] = best.summary.speedup;
      row["speedup_all_runs"] = all;
      row["load_s"] = best.load_s;
      row["flight_s"] = best.flight_s;
      row["finish_s"] = best.finish_s;
      row["process_over_flight"] = best.process_s() / best.flight_s;
      // The same job as its own process, `repeat` times; the fastest whole process counts.
      Spawned spawned;
      for (int k = 0; k < o.repeat; ++k) {
        const Spawned sp = spawn_run(job.table, out(k % 2));
        if (k == 0 || sp.process_s < spawned.process_s) spawned = sp;
      }
      row["spawned_process"] = {{"process_s", spawned.process_s},
                                {"flight_s", spawned.flight_s},
                                {"process_over_flight", spawned.process_s / spawned.flight_s}};
      row["profiled_speedup"] = p.summary.speedup;
      row["parts"] = parts;
    }
    row["meets_target"] = row["speedup"].get<double>() >= job.target;
    all_met = all_met && row["meets_target"].get<bool>();
    rows.push_back(row);
  }

  if (o.json) {
    fmt::print("{}\n", nlohmann::json{{"jobs", rows}, {"all_targets_met", all_met}}.dump(2));
    return 0;
  }
  fmt::print("{:<28} {:>9} {:>7} {:>6}  {:>8} {:>9} {:>8} {:>8}  {:>10} {:>9} {:>8}\n", "job", "speed-up", "target", "met",
             "load ms", "flight ms", "files ms", "process", "own proc.", "flight ms", "process");
  for (const auto& r : rows) {
    const bool flight = r.contains("load_s");
    fmt::print("{:<28} {:>8.0f}x {:>6.0f}x {:>6}  ", r["job"].get<std::string>(), r["speedup"].get<double>(),
               r["target"].get<double>(), r["meets_target"].get<bool>() ? "yes" : "no");
    if (flight)
      fmt::print("{:>8.1f} {:>9.1f} {:>8.1f} {:>7.2f}x  {:>7.1f} ms {:>9.1f} {:>7.2f}x\n", 1e3 * r["load_s"].get<double>(),
                 1e3 * r["flight_s"].get<double>(), 1e3 * r["finish_s"].get<double>(), r["process_over_flight"].get<double>(),
                 1e3 * r["spawned_process"]["process_s"].get<double>(), 1e3 * r["spawned_process"]["flight_s"].get<double>(),
                 r["spawned_process"]["process_over_flight"].get<double>());
    else
      fmt::print("\n");
  }
  fmt::print("\nwhere the flight's time goes (us of wall per simulated second; share of the flight), from one profiled run:\n");
  fmt::print("{:<28}", "job");
  for (int i = 0; i < exec::kProfileParts; ++i) fmt::print(" {:>14}", exec::profile_part_name(static_cast<exec::ProfilePart>(i)));
  fmt::print(" {:>14}\n", "profiler");
  for (const auto& r : rows) {
    if (!r.contains("parts")) continue;
    fmt::print("{:<28}", r["job"].get<std::string>());
    for (int i = 0; i < exec::kProfileParts; ++i) {
      const auto& part = r["parts"][exec::profile_part_name(static_cast<exec::ProfilePart>(i))];
      fmt::print(" {:>7.0f} ({:>3.0f}%)", part["us_per_sim_second"].get<double>(), 100.0 * part["share"].get<double>());
    }
    fmt::print(" {:>7.0f} ({:>3.0f}%)\n", r["profiler"]["us_per_sim_second"].get<double>(),
               100.0 * r["profiler"]["share"].get<double>());
  }
  for (const auto& r : rows)
    if (r.contains("profiler")) {
      fmt::print("(profiler: the profiled run's own clock reads, ~{:.0f} ns each, taken out of the part each fell in)\n",
                 r["profiler"]["clock_read_ns"].get<double>());
      break;
    }
  fmt::print("\nall targets met: {}\n", all_met ? "yes" : "no");
  return 0;
}

}  // namespace

void add_bench_speed_command(CLI::App& bench, Action& action) {
  auto* cmd = bench.add_subcommand("speed", "Lockstep speed-ups of the reference jobs against their targets, and where the time goes");
  auto opt = std::make_shared<SpeedOptions>();
  cmd->add_option("--repeat", opt->repeat, "plain runs per job; the fastest is the figure (default 3)")->check(CLI::Range(1, 20));
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->callback([&action, opt] { action = [opt] { return bench_speed(*opt); }; });
}

}  // namespace spheres::app
