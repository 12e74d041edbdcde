// `sphere_sim run FILE [--set KEY.PATH=VALUE]... [--out DIR] [--force] [--seed N] [--realtime] [--record DIR] [--quiet]
//  [--view [--view-port P]] [--pace X]`:
// flies a maneuver table with the plant in lockstep (default) or real time; writes telemetry CSVs
// and summary.json to DIR; with --record, raw session logs (src/core/RAWLOG.md) per sphere.
// DIR must be empty or new unless --force (then an earlier run's files in it are removed first);
// the default out/<table name> is reused that way. The folder is locked while the run writes it.
// Exit 0 when every test completed and every sphere is judged fine by the truth; 1 when a test
// did not finish within the duration limit or a sphere was lost (estimator diverged, left the
// volume, ended farther than simulation.target_tolerance from its target: each reason printed);
// 2 on bad input or a bad environment, before anything flies, or when an error stopped the run
// (a module that threw, a file that could not be written: one `error:` line, summary.json says
// so); 128 + signal when SIGINT/SIGTERM stopped it (files flushed and closed, run.interrupted).
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <csignal>
#include <memory>
#include <mutex>
#include <thread>

#include <fmt/core.h>

#include "child_process.hpp"
#include "command.hpp"
#include "set_option.hpp"
#include "simulation.hpp"

namespace spheres::app {
namespace {

// A signal handler can only reach a flag of static storage; this is the one such object.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

// Polls the signal flag for the simulation; joined by its destructor on every path out of the
// run, so that an exception never meets a joinable thread (which used to abort with exit 134).
// A handler may only set the flag, so the flag is polled (every 20 ms); the end of the run wakes
// the thread at once. (It used to sleep its 20 ms out: every run's exit waited 10 ms on average
// for it, a quarter of example 3's whole flight.)
class SignalWatcher {
 public:
  explicit SignalWatcher(sim::Simulation& s)
      : thread_([this, &s] {
          std::unique_lock<std::mutex> lock(mutex_);
          while (!finished_) {
            if (g_stop_signal) s.request_stop(static_cast<int>(g_stop_signal));
            wake_.wait_for(lock, std::chrono::milliseconds(20));
          }
        }) {}
  ~SignalWatcher() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      finished_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  SignalWatcher(const SignalWatcher&) = delete;
  SignalWatcher& operator=(const SignalWatcher&) = delete;

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  bool finished_ = false;
  std::thread thread_;  // last: starts once the flag, the mutex and the condition exist
};

void print_summary(const sim::SimSummary& s) {
  fmt::print("{} s simulated in {:.2f} s ({:.0f}x real time, {} scheduler, seed {})\n", s.sim_seconds, s.wall_seconds,
             s.speedup, s.scheduler, s.seed);
  if (!s.realtime_notice.empty()) fmt::print("note: {}\n", s.realtime_notice);
  for (const auto& x : s.spheres) {
    const std::string final_error = x.tests_completed > 0 ? fmt::format("{:.4f} m {:.2f} deg", x.final_position_error_m,
                                                                        x.final_attitude_error_deg)
                                                          : "none (no test ended)";
    fmt::print("sphere {}: {}/{} tests, {} maneuvers, final error {}, estimation RMS {:.4f} m {:.2f} deg, "
               "{:.2f} thruster-s{}{}\n",
               x.id, x.tests_completed, x.tests_expected, x.maneuvers_run, final_error,
               x.estimation_position_rms_m, x.estimation_attitude_rms_deg,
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
  auto force = std::make_shared<bool>(false);
  cmd->add_option("file", opt->table, "maneuver table (config/tests/*.yaml)")->required()->check(CLI::ExistingFile);
  auto overrides = std::make_shared<std::vector<config::Override>>();
  add_set_option(*cmd, overrides);
  cmd->add_option("--out", opt->out_dir,
                  "folder for telemetry CSVs and summary.json, new or empty (default: out/<table name>, reused)");
  cmd->add_flag("--force", *force, "write into a non-empty --out (and --record): an earlier run's files there are removed first");
  auto* seed_opt = cmd->add_option("--seed", *seed, "overrides simulation.seed")->check(CLI::Range(0LL, 2147483647LL));
  cmd->add_flag("--realtime", opt->realtime, "real-time scheduler (threads, SCHED_FIFO) instead of lockstep");
  cmd->add_flag("!--every-ms", opt->quiet_spans,
                "lockstep: step every millisecond, none in quiet spans (the same bytes, slower: for checking that)");
  cmd->add_option("--record", opt->record_dir,
                  "folder for raw session logs: sphereN.rawlog (IMU, IR, ToF, valve commands) and sphereN.truth.rawlog");
  cmd->add_flag("--quiet", *quiet, "no live progress");
  auto view = std::make_shared<bool>(false);
  auto view_port = std::make_shared<int>(8765);
  cmd->add_flag("--view", *view,
                "live 3-D view in the browser (sphere_view, on 127.0.0.1): a lockstep run is paced for viewing "
                "(--pace, default 1), a --realtime one keeps the wall clock; the view stays up after the run until Ctrl-C");
  cmd->add_option("--view-port", *view_port, "port of the view on 127.0.0.1 (default 8765)")->check(CLI::Range(1, 65535));
  auto* pace_opt = cmd->add_option("--pace", opt->pace, "lockstep paced: simulated seconds per wall second (1, 10, 100, ...)")
                       ->check(CLI::Range(0.01, 10000.0));
  auto rate = std::make_shared<double>(0.0);
  auto* rate_opt = cmd->add_option("--telemetry-rate", *rate, "telemetry rows per second at most (default: one per control job)")
                       ->check(CLI::Range(0.001, 1000.0));
  cmd->callback([&action, opt, seed, quiet, seed_opt, force, rate, rate_opt, overrides, view, view_port, pace_opt] {
    action = [opt, seed, quiet, seed_opt, force, rate, rate_opt, overrides, view, view_port, pace_opt]() -> int {
      opt->overrides = *overrides;
      if (*seed_opt) opt->seed = static_cast<std::uint64_t>(*seed);
      if (*rate_opt) opt->telemetry_rate_hz = *rate;
      opt->out_reuse = *force ? util::RunDirectory::Reuse::ReplaceOurs : util::RunDirectory::Reuse::RefuseNonEmpty;
      if (opt->out_dir.empty()) {  // the default folder belongs to this table's runs: reused
        std::string stem = opt->table.substr(opt->table.find_last_of('/') + 1);
        stem = stem.substr(0, stem.find_last_of('.'));
        opt->out_dir = "out/" + stem;
        opt->out_reuse = util::RunDirectory::Reuse::ReplaceOurs;
      }
      opt->progress = !*quiet && isatty(STDERR_FILENO);
      // Loads and checks everything, and prepares the folders, before anything flies.
      sim::Simulation simulation(*opt);
      if (const double bytes = simulation.telemetry_estimate_bytes(); bytes > sim::kTelemetryWarnBytes)
        fmt::print(stderr,
                   "warning: the telemetry may grow to {:.1f} GB if the run lasts its duration limit of {} s; "
                   "--telemetry-rate HZ writes fewer rows\n",
                   bytes / 1e9, simulation.duration_limit());
      if (simulation.pads_filter() == estimation::FilterKind::Thesis && simulation.duration_limit() > sim::kThesisFilterWarnSeconds)
        fmt::print(stderr,
                   "warning: the thesis filter estimates no gyro biases, which walk over hours (a 24 h hold "
                   "diverged after 12 h); for a duration limit of {} s fly pads: {{filter: mekf}}\n",
                   simulation.duration_limit());
      if (*pace_opt && opt->realtime) throw std::invalid_argument("--pace paces the lockstep; a --realtime run keeps the wall clock");
      if (*view && !*pace_opt && !opt->realtime) opt->pace = 1.0;
      std::signal(SIGINT, on_stop_signal);
      std::signal(SIGTERM, on_stop_signal);
      // The view reads the telemetry files this run writes, in a process of its own: the flight
      // never waits for a browser.
      std::unique_ptr<ChildProcess> viewer;
      if (*view) {
        viewer = std::make_unique<ChildProcess>(
            std::vector<std::string>{sibling_program("sphere_view", "SPHERES_VIEW_BIN"), opt->out_dir, "--follow", "--port",
                                     std::to_string(*view_port), "--table", opt->table},
            "");
        if (opt->realtime) fmt::print("view: http://127.0.0.1:{}/ (real time)\n", *view_port);
        else fmt::print("view: http://127.0.0.1:{}/ (pace {}x)\n", *view_port, opt->pace);
        std::fflush(stdout);
      }
      sim::SimSummary s;
      {
        const SignalWatcher watcher(simulation);  // the stop flag reaches the run through request_stop
        s = simulation.run();
      }
      print_summary(s);
      print_raw_logs(s);
      fmt::print("telemetry and summary.json in {}/ (plots: /usr/bin/python3 apps/plot_telemetry.py {})\n", opt->out_dir,
                 opt->out_dir);
      if (!s.error.empty()) fmt::print(stderr, "error: {}\n", s.error);
      if (s.interrupted_by_signal != 0 && s.error.empty())
        fmt::print(stderr, "sphere_sim: interrupted by {}; the files written so far are complete\n",
                   sim::signal_name(s.interrupted_by_signal));
      if (viewer) {
        if (!g_stop_signal) {
          fmt::print("the view stays at http://127.0.0.1:{}/ for replay; Ctrl-C ends it\n", *view_port);
          std::fflush(stdout);
        }
        while (!g_stop_signal && !viewer->poll()) usleep(50000);
        viewer->stop();
      }
      return s.exit_code;
    };
  });
}

}  // namespace spheres::app
