// `sphere_sim run FILE [--out DIR] [--seed N] [--realtime] [--record DIR] [--quiet]`: flies a
// maneuver table with the plant in lockstep (default) or real time; writes telemetry CSVs and
// summary.json to DIR; with --record, raw session logs (src/core/RAWLOG.md) per sphere.
// Exit 0 when every test completed and every sphere is judged fine by the truth; 1 when a test
// did not finish within the duration limit or a sphere was lost (estimator diverged, left the
// volume, ended farther than simulation.target_tolerance from its target: each reason printed);
// 2 on bad input. SIGINT/SIGTERM stop the run cleanly: files are flushed and closed.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <memory>
#include <thread>

#include <fmt/core.h>

#include "command.hpp"
#include "simulation.hpp"

namespace spheres::app {
namespace {

// A signal handler can only reach a flag of static storage; this is the one such object.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int) { g_stop_signal = 1; }

void print_summary(const sim::SimSummary& s) {
  fmt::print("{} s simulated in {:.2f} s ({:.0f}x real time, {} scheduler, seed {})\n", s.sim_seconds, s.wall_seconds,
             s.speedup, s.scheduler, s.seed);
  if (!s.realtime_notice.empty()) fmt::print("note: {}\n", s.realtime_notice);
  for (const auto& x : s.spheres) {
    fmt::print("sphere {}: {}/{} tests, {} maneuvers, final error {:.4f} m {:.2f} deg, estimation RMS {:.4f} m {:.2f} deg, "
               "{:.2f} thruster-s{}{}\n",
               x.id, x.tests_completed, x.tests_expected, x.maneuvers_run, x.final_position_error_m,
               x.final_attitude_error_deg, x.estimation_position_rms_m, x.estimation_attitude_rms_deg,
               x.propellant_thruster_seconds, x.left_volume ? ", LEFT THE VOLUME" : "",
               x.velocity_nulled ? ", velocity nulled" : "");
    if (s.scheduler == "realtime") {
      fmt::print("  {:<11} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}\n", "task", "jobs", "late p50", "p99", "p99.9",
                 "max [us]", "run avg", "run max", "overruns");
      for (const auto& t : x.timing)
        fmt::print("  {:<11} {:>8} {:>9.0f} {:>9.0f} {:>9.0f} {:>9.0f} {:>9.1f} {:>9.1f} {:>8}\n", t.task, t.jobs, t.p50_us,
                   t.p99_us, t.p999_us, t.max_us, t.run_avg_us, t.run_max_us, t.overruns);
    }
  }
  for (const std::string& f : s.failures) fmt::print(stderr, "failed: {}\n", f);
}

void print_raw_logs(const sim::SimSummary& s) {
  for (const exec::RecorderStats& r : s.raw_logs) {
    if (r.truth > 0 || r.written == 0)
      fmt::print("raw log {}: {} truth records, {} dropped\n", r.path, r.truth, r.dropped);
    else
      fmt::print("raw log {}: {} records ({} IMU, {} IR, {} ToF, {} valve), {} dropped\n", r.path, r.written, r.imu,
                 r.ir, r.tof, r.valves, r.dropped);
  }
  if (!s.raw_logs.empty()) fmt::print("read them with: python3 apps/read_rawlog.py FILE\n");
}

}  // namespace

void add_run_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("run", "Fly a maneuver table in simulation");
  auto opt = std::make_shared<sim::SimOptions>();
  auto seed = std::make_shared<long long>(0);
  auto quiet = std::make_shared<bool>(false);
  cmd->add_option("file", opt->table, "maneuver table (config/tests/*.yaml)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", opt->out_dir, "folder for telemetry CSVs and summary.json (default: out/<table name>)");
  auto* seed_opt = cmd->add_option("--seed", *seed, "overrides simulation.seed")->check(CLI::Range(0LL, 2147483647LL));
  cmd->add_flag("--realtime", opt->realtime, "real-time scheduler (threads, SCHED_FIFO) instead of lockstep");
  cmd->add_option("--record", opt->record_dir,
                  "folder for raw session logs: sphereN.rawlog (IMU, IR, ToF, valve commands) and sphereN.truth.rawlog");
  cmd->add_flag("--quiet", *quiet, "no live progress");
  cmd->callback([&action, opt, seed, quiet, seed_opt] {
    action = [opt, seed, quiet, seed_opt]() -> int {
      if (*seed_opt) opt->seed = static_cast<std::uint64_t>(*seed);
      if (opt->out_dir.empty()) {
        std::string stem = opt->table.substr(opt->table.find_last_of('/') + 1);
        stem = stem.substr(0, stem.find_last_of('.'));
        opt->out_dir = "out/" + stem;
      }
      opt->progress = !*quiet && isatty(STDERR_FILENO);
      sim::Simulation simulation(*opt);  // loads and checks everything before anything flies
      std::signal(SIGINT, on_stop_signal);
      std::signal(SIGTERM, on_stop_signal);
      // The stop flag is polled through the simulation's own stop request.
      std::thread watcher;
      std::atomic<bool> finished{false};
      watcher = std::thread([&] {
        while (!finished.load()) {
          if (g_stop_signal) simulation.request_stop();
          usleep(20000);
        }
      });
      // run() ends with sci::ModuleError when a module throws: the watcher is joined either way.
      struct JoinWatcher {
        std::atomic<bool>& done;
        std::thread& thread;
        ~JoinWatcher() {
          done.store(true);
          if (thread.joinable()) thread.join();
        }
      } join_watcher{finished, watcher};
      const sim::SimSummary s = simulation.run();
      finished.store(true);
      watcher.join();
      print_summary(s);
      print_raw_logs(s);
      fmt::print("telemetry and summary.json in {}/ (plots: /usr/bin/python3 apps/plot_telemetry.py {})\n", opt->out_dir,
                 opt->out_dir);
      if (g_stop_signal) return 1;
      return s.exit_code;
    };
  });
}

}  // namespace spheres::app
