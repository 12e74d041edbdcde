// sphere_hil: flies a maneuver table on the hardware-in-the-loop substitute (docs/DESIGN.md §7): starts
// sphere_plant, one sphere_exec per sphere of the table and the scripted ground (sphere_ctl
// --script) on one DDS domain, shows progress, and ends with the outputs and exit codes of
// sphere_sim run (the plant writes the CSVs and summary.json).
//   sphere_hil run TABLE [--out DIR] [--seed N] [--realtime [--external-ground]] [--view [--view-port P]] [--record DIR] [--domain D]
//                  [--transport shm|udp] [--quiet]
//                        [--secure [--security-dir DIR]] [--restart-exec N@T[+D]]...
//   sphere_hil bench rtt [--trips N] [--secure] ...: the wires' round-trip time (bench_rtt.hpp)
// --secure: DDS Security on every wire (src/plant/hil/README.md, "DDS Security"); without a
// --security-dir (or SPHERES_SECURITY_DIR), a fresh set made by sphere_security for this session.
// --record DIR: raw session logs (src/core/RAWLOG.md): every sphere_exec writes DIR/sphereN.rawlog
// (told the plant's seed and air temperature for the header), sphere_plant DIR/sphereN.truth.rawlog.
// --restart-exec N@T[+D] (real time): kill -9 sphere N's sphere_exec T s after the processes
// started and start it again D s later (default 0.5), as a fault campaign's exec_restart does: the
// plant closes its valves when its heartbeat lapses, and it rejoins powered off. Such a session's
// wires are UDP on 127.0.0.1 unless --transport is given (a process killed over shared memory can
// stall the others: src/plant/hil/README.md, "kill -9 over shared memory").
// Every child is stopped by its PID on exit, error, SIGINT or SIGTERM (children.hpp).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "bench_rtt.hpp"
#include "children.hpp"
#include "shm_cleanup.hpp"
#include "node_options.hpp"
#include "simulation.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/plant/plant.hpp"

namespace {

using namespace spheres;

struct RunOptions {
  std::string table, out_dir;
  std::string record_dir;
  std::optional<long long> seed;
  bool quiet = false;
  bool realtime = false;
  bool external_ground = false;  // the ground node is another program (a typed panel, apps/python/ground.py)
  bool view = false;             // sphere_view follows the session's telemetry in the browser
  int view_port = 8765;
  std::optional<double> node_timeout;  ///< passed to every process: a node or the plant hung this long fails the run
  hilnode::WireOptions wires;
  struct Restart {
    int sphere = 0;
    double at_s = 0.0, down_s = 0.5;
    bool killed = false, restarted = false;
  };
  std::vector<Restart> restarts;
};

// N@T or N@T+D: sphere N, T seconds after the start, down for D seconds.
RunOptions::Restart parse_restart(const std::string& spec) {
  RunOptions::Restart r;
  char at = 0, plus = 0;
  double down = 0.5;
  std::istringstream in(spec);
  bool ok = static_cast<bool>(in >> r.sphere >> at >> r.at_s) && at == '@';
  if (ok && (in >> plus)) ok = plus == '+' && static_cast<bool>(in >> down);
  char extra = 0;
  if (ok && (in >> extra)) ok = false;
  if (!ok || r.sphere < 1 || r.sphere > 3 || !std::isfinite(r.at_s) || r.at_s <= 0.0 || !std::isfinite(down) || down < 0.0 ||
      down > 60.0)
    throw std::invalid_argument("--restart-exec: '" + config::one_line(spec) + "' is not N@T[+D] (sphere 1..3, T > 0 s, 0 <= D <= 60 s)");
  r.down_s = down;
  return r;
}

// A summary figure; NaN when summary.json holds null (nlohmann writes a NaN figure, e.g. the
// attitude error of an estimate that ran away, as null).
double figure(const nlohmann::json& j, const char* key) {
  const auto& v = j.at(key);
  return v.is_number() ? v.get<double>() : std::nan("");
}

void print_summary(const nlohmann::json& j) {
  const auto& r = j.at("run");
  fmt::print("{:.3f} s flown in {:.2f} s ({:.0f}x real time, {} scheduler, seed {})\n", figure(r, "sim_seconds"),
             figure(r, "wall_seconds"), figure(r, "speedup"), r.at("scheduler").get<std::string>(),
             r.at("seed").get<std::uint64_t>());
  for (const auto& s : j.at("spheres"))
    fmt::print("sphere {}: {}/{} tests, {} maneuvers, final error {:.4f} m {:.2f} deg, estimation RMS {:.4f} m, {:.2f} "
               "thruster-s{}\n",
               s.at("id").get<int>(), s.at("tests_completed").get<int>(), s.at("tests_expected").get<int>(),
               s.at("maneuvers_run").get<int>(), figure(s, "final_position_error_m"), figure(s, "final_attitude_error_deg"),
               figure(s, "estimation_position_rms_m"), figure(s, "propellant_thruster_seconds"),
               s.at("left_volume").get<bool>() ? ", LEFT THE VOLUME" : "");
  for (const auto& f : r.at("failures")) fmt::print(stderr, "failed: {}\n", f.get<std::string>());
}

/// A set made by sphere_security in a private temporary folder (0700, mkdtemp), removed with this
/// object: the session's keys do not outlive it.
struct EphemeralSecuritySet {
  std::string dir;
  EphemeralSecuritySet() {
    const std::string script = hilnode::find_program("sphere_security");  // before the folder: a throw leaves none
    std::string templ = (std::filesystem::temp_directory_path() / "spheres_security_XXXXXX").string();
    if (!mkdtemp(templ.data())) throw std::runtime_error("cannot make a temporary folder for the DDS Security set");
    dir = templ;
    hilnode::Children maker;
    hilnode::Child& c = maker.start("sphere_security", {script, dir, "--quiet"});
    while (maker.poll() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (c.status != 0) {
      remove();
      throw std::runtime_error("sphere_security could not make a DDS Security set (exit " + std::to_string(c.status) + ")");
    }
  }
  ~EphemeralSecuritySet() { remove(); }
  EphemeralSecuritySet(const EphemeralSecuritySet&) = delete;
  EphemeralSecuritySet& operator=(const EphemeralSecuritySet&) = delete;
  void remove() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

int run(RunOptions o) {
  const std::atomic<bool>& stop = hilnode::install_stop_signals();
  if (o.out_dir.empty()) {
    std::string stem = o.table.substr(o.table.find_last_of('/') + 1);
    o.out_dir = "out/" + stem.substr(0, stem.find_last_of('.'));
  }
  // Everything is loaded and checked here first, as sphere_sim run does: bad input starts nothing.
  sim::SimOptions check;
  check.table = o.table;
  sim::Simulation validated(check);
  std::vector<int> ids;
  for (const auto& s : validated.plant().scenario().spheres) ids.push_back(s.id);
  if (o.external_ground && !o.realtime)
    throw std::invalid_argument("--external-ground: needs --realtime (in lockstep the ground is the table's script)");
  if (!o.restarts.empty() && !o.realtime)
    throw std::invalid_argument("--restart-exec: needs --realtime (in lockstep a killed executive ends the run)");
  for (const auto& r : o.restarts)
    if (std::find(ids.begin(), ids.end(), r.sphere) == ids.end())
      throw std::invalid_argument("--restart-exec: the table has no sphere " + std::to_string(r.sphere));
  // The raw logs' header facts the executives cannot know: the plant's seed and the air temperature.
  std::vector<std::string> exec_record;
  if (!o.record_dir.empty())
    exec_record = {"--record", o.record_dir, "--seed",
                   std::to_string(o.seed ? static_cast<std::uint64_t>(*o.seed) : validated.plant().scenario().seed),
                   "--air-temperature", fmt::format("{}", validated.plant().scenario().testbed.temperature)};

  // --secure: every child authenticates with its own identity of one set (security.hpp); without
  // a set given, a fresh one for this session only, in a private temporary folder removed at exit.
  std::optional<EphemeralSecuritySet> session_set;
  if (o.wires.secure) {
    if (o.wires.security_dir.empty()) {
      session_set.emplace();
      o.wires.security_dir = session_set->dir;
      if (!o.quiet) fmt::print(stderr, "sphere_hil: a fresh DDS Security set for this session in {}\n", session_set->dir);
    }
    std::vector<std::string> identities = {"plant", "ground"};
    for (int id : ids) identities.push_back(hil::sphere_identity(id));
    for (const std::string& id : identities) hil::check_security_files({o.wires.security_dir, id});
  }

  const std::string plant = hilnode::find_program("sphere_plant");
  const std::string exec = hilnode::find_program("sphere_exec");
  const std::string ctl = hilnode::find_program("sphere_ctl");
  const std::vector<std::string> wire_args = o.wires.args();  // domain, transport, interface, peers
  auto with_wires = [&](std::vector<std::string> a) {
    a.insert(a.end(), wire_args.begin(), wire_args.end());
    return a;
  };
  std::error_code ec;
  std::filesystem::remove(o.out_dir + "/summary.json", ec);  // a summary left by an earlier run must not pass for this one

  // What a run killed hard left in /dev/shm goes first (shm_cleanup.hpp).
  const hilnode::ShmCleanup cleaned = hilnode::clean_stale_shm();
  if (!o.quiet && !cleaned.removed.empty())
    fmt::print(stderr, "sphere_hil: removed {} stale Fast DDS files from /dev/shm\n", cleaned.removed.size());
  hilnode::Children children;
  std::vector<std::string> plant_args = with_wires({plant, o.table, "--out", o.out_dir});
  if (o.seed) plant_args.insert(plant_args.end(), {"--seed", std::to_string(*o.seed)});
  if (!o.record_dir.empty()) plant_args.insert(plant_args.end(), {"--record", o.record_dir});
  if (!o.quiet && isatty(STDERR_FILENO)) plant_args.push_back("--progress");
  auto mode = [&](std::vector<std::string> a) {
    if (o.realtime) a.push_back("--realtime");
    if (o.node_timeout) a.insert(a.end(), {"--node-timeout", fmt::format("{}", *o.node_timeout)});
    return a;
  };
  children.start("sphere_plant", mode(plant_args));
  for (int id : ids) {
    std::vector<std::string> a = with_wires({exec, o.table, "--sphere", std::to_string(id)});
    a.insert(a.end(), exec_record.begin(), exec_record.end());
    children.start("sphere_exec " + std::to_string(id), mode(a));
  }
  if (!o.external_ground) children.start("sphere_ctl", mode(with_wires({ctl, "--script", o.table})));
  // The view reads the telemetry files the plant writes; it ends with the session (replay
  // afterwards: sphere_view DIR).
  if (o.view) {
    children.start("sphere_view", {hilnode::find_program("sphere_view"), o.out_dir, "--follow", "--port",
                                   std::to_string(o.view_port), "--table", o.table});
    fmt::print("view: http://127.0.0.1:{}/\n", o.view_port);
    std::fflush(stdout);
  }
  if (!o.quiet)
    for (const auto& c : children.all()) fmt::print(stderr, "sphere_hil: started {} (pid {})\n", c.name, c.pid);

  int failed_child = 0;
  std::string failure;
  const auto started = std::chrono::steady_clock::now();
  while (children.poll() > 0) {
    if (stop.load()) break;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    for (auto& r : o.restarts) {  // --restart-exec: kill by PID, then the same command again
      const std::string name = "sphere_exec " + std::to_string(r.sphere);
      if (!r.killed && t >= r.at_s) {
        r.killed = true;
        if (children.kill_hard(name) && !o.quiet) fmt::print(stderr, "sphere_hil: killed {} (kill -9) at {:.2f} s\n", name, t);
      } else if (r.killed && !r.restarted && t >= r.at_s + r.down_s) {
        const hilnode::Child* old = children.find(name);
        if (!old->exited) continue;  // not reaped yet
        r.restarted = true;
        const std::vector<std::string> argv = old->argv;
        const hilnode::Child& c = children.start(name, argv);
        if (!o.quiet) fmt::print(stderr, "sphere_hil: restarted {} (pid {}) at {:.2f} s\n", name, c.pid, t);
      }
    }
    for (const auto& c : children.all())
      if (c.exited && c.status != 0 && !c.killed && failed_child == 0) {
        failed_child = c.status;
        failure = c.name + " exited with status " + std::to_string(c.status);
      }
    if (failed_child != 0) break;
    const hilnode::Child* p = children.find("sphere_plant");
    if (p && p->exited) {  // the plant is done: the nodes follow within seconds
      if (o.view) children.kill_hard("sphere_view");  // it holds no files: nothing to flush
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
      while (children.poll() > 0 && std::chrono::steady_clock::now() < until && !stop.load())
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  children.stop_all(std::chrono::milliseconds(5000));
  // A child that ended by a signal — an executive killed on purpose (--restart-exec), or one that
  // did not stop within the grace and got SIGKILL — left its Fast DDS files; every process of this
  // session has ended, so what is stale now is theirs (clean_stale_shm touches nothing in use).
  bool signalled = !o.restarts.empty();
  for (const auto& c : children.all()) signalled = signalled || c.status > 128;
  if (signalled) hilnode::clean_stale_shm();
  for (const auto& c : children.all())
    if (c.status != 0 && !c.killed && failure.empty()) failure = c.name + " exited with status " + std::to_string(c.status);

  if (stop.load()) {
    fmt::print(stderr, "sphere_hil: stopped by signal {}; every child stopped\n", hilnode::stop_signal());
    return 128 + hilnode::stop_signal();
  }
  std::ifstream in(o.out_dir + "/summary.json");
  if (!in) {
    fmt::print(stderr, "sphere_hil: the run failed ({}); no summary.json\n", failure.empty() ? "unknown" : failure);
    return failed_child == hilnode::kExitBadInput ? hilnode::kExitBadInput : hilnode::kExitNotFinished;
  }
  const nlohmann::json j = nlohmann::json::parse(in);
  print_summary(j);
  fmt::print("telemetry and summary.json in {}/\n", o.out_dir);
  if (!o.record_dir.empty())
    fmt::print("raw logs in {}/ (sphereN.rawlog, sphereN.truth.rawlog; python3 apps/read_rawlog.py FILE)\n", o.record_dir);
  const hilnode::Child* p = children.find("sphere_plant");
  if (!failure.empty()) fmt::print(stderr, "sphere_hil: {}\n", failure);
  if (p && p->status != 0) return p->status;
  return failure.empty() ? j.at("run").at("exit_code").get<int>() : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fly a maneuver table on the hardware-in-the-loop substitute (sphere_plant + one sphere_exec per sphere)",
               "sphere_hil"};
  app.require_subcommand(1);
  RunOptions o;
  long long seed = 0;
  auto* cmd = app.add_subcommand("run", "start the plant, the executives and the scripted ground, fly, collect");
  cmd->add_option("TABLE", o.table, "maneuver table (YAML)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", o.out_dir, "folder for telemetry CSVs and summary.json (default: out/<table name>)");
  auto* seed_opt = cmd->add_option("--seed", seed, "overrides simulation.seed")->check(CLI::Range(0LL, 2147483647LL));
  cmd->add_flag("--quiet", o.quiet, "no progress");
  cmd->add_flag("--realtime", o.realtime, "the plant ticks at 1 kHz by the wall clock, the executives in real time");
  cmd->add_flag("--view", o.view, "follow the session in the browser (sphere_view on 127.0.0.1) while it runs");
  cmd->add_option("--view-port", o.view_port, "port of the view (default 8765)")->check(CLI::Range(1, 65535));
  cmd->add_flag("--external-ground", o.external_ground,
                "(with --realtime) start no scripted ground: the ground is another program on the domain, "
                "`sphere_ctl` typed or apps/python/ground.py (Cyclone DDS)");
  cmd->add_option("--record", o.record_dir,
                  "folder for raw session logs: sphereN.rawlog from each sphere_exec, sphereN.truth.rawlog from the plant");
  double node_timeout = 30.0;
  auto* timeout_opt = cmd->add_option("--node-timeout", node_timeout,
                                      "seconds a process may make no progress before the run counts as hung (default 30)")
                          ->check(CLI::Range(1.0, 3600.0));
  hilnode::add_wire_options(*cmd, o.wires, hilnode::SecuritySet::may_generate);
  std::vector<std::string> restarts;
  cmd->add_option("--restart-exec", restarts,
                  "N@T[+D] (with --realtime): kill -9 sphere N's sphere_exec T s after the start, restart it D s later "
                  "(default 0.5); repeatable; the wires are UDP on 127.0.0.1 unless --transport says otherwise");

  hilnode::RttOptions rtt;
  auto* bench = app.add_subcommand("bench", "measure the HIL wires");
  bench->require_subcommand(1);
  auto* rtt_cmd = bench->add_subcommand(
      "rtt", "round-trip time of a small sample between two participants over the transport (bench_rtt.hpp)");
  rtt_cmd->add_option("--trips", rtt.trips, "round trips measured (default 10000, after 200 to warm up)")
      ->check(CLI::Range(1, 10000000));
  rtt_cmd->add_flag("--json", rtt.json, "print the figures as one JSON object");
  hilnode::add_wire_options(*rtt_cmd, rtt.wires, hilnode::SecuritySet::may_generate);

  if (const auto rc = hilnode::parse_command_line(app, argc, argv)) return *rc;
  if (*seed_opt) o.seed = seed;
  if (*timeout_opt) o.node_timeout = node_timeout;
  for (const std::string& r : restarts) {
    try {
      o.restarts.push_back(parse_restart(r));
    } catch (const std::invalid_argument& e) {
      fmt::print(stderr, "error: {}\n", e.what());
      return hilnode::kExitBadInput;
    }
  }
  // A session that kills executives on purpose flies over UDP on 127.0.0.1 unless told otherwise:
  // Fast DDS 2.9.1's shared-memory transport stalls the other processes when one dies holding a
  // port's mutex (real-time kill -9 under ASan, 2 of 35 runs: the plant and the other executive
  // lost each other's heartbeats for 5 s and more, and that executive gave up its flight).
  if (!o.restarts.empty() && cmd->get_option("--transport")->count() == 0) o.wires.transport = "udp";
  if (*rtt_cmd)
    return hilnode::guarded_main("sphere_hil", [&] {
      std::optional<EphemeralSecuritySet> session_set;
      if (rtt.wires.secure && rtt.wires.security_dir.empty()) rtt.wires.security_dir = session_set.emplace().dir;
      return hilnode::bench_rtt(rtt);
    });
  return hilnode::guarded_main("sphere_hil", [&] { return run(o); });
}
