// sphere_plant: the test bed's physics (the in-process plant of sphere_sim: ODE world, thrusters,
// IMU, ultrasound, radio) in a process of its own, serving one sphere_exec per sphere and the
// ground (sphere_ctl --script) over DDS (docs/DESIGN.md §7). It owns simulated time (plant_node.hpp),
// joins the truth into the spheres' telemetry and writes the same CSVs and summary.json as
// sphere_sim run.
//   sphere_plant TABLE [--out DIR] [--seed N] [--realtime] [--record DIR] [--domain D] [--transport shm|udp] [--progress]
// --record DIR writes each sphere's truth (the plant's state every 10 ms) to DIR/sphereN.truth.rawlog;
// the sensor logs are the executives' (sphere_exec --record).
// Exit codes: as sphere_sim run (0 success, 1 a test did not finish or a sphere was lost, or a
// node vanished; 2 bad input), 130/143 when stopped by SIGINT/SIGTERM.
#include <cstdio>
#include <exception>

#include <fmt/core.h>

#include "node_options.hpp"
#include "plant_node.hpp"
#include "shm_cleanup.hpp"

int main(int argc, char** argv) {
  using namespace spheres;
  CLI::App app{"the test bed's physics for sphere_exec processes over DDS (lockstep: it owns simulated time)",
               "sphere_plant"};
  hilnode::PlantNodeOptions opt;
  std::uint64_t seed = 0;
  hilnode::WireOptions wires;
  bool clean_shm = false;
  app.add_option("TABLE", opt.table, "maneuver table (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("--out", opt.out_dir, "directory for the telemetry CSVs and summary.json");
  app.add_option("--record", opt.record_dir, "directory for the raw truth logs sphereN.truth.rawlog (src/core/RAWLOG.md)");
  auto* seed_opt = app.add_option("--seed", seed, "overrides simulation.seed");
  app.add_option("--wait-peers", opt.wait_peers_s, "seconds to wait for every node at start")->check(CLI::Range(0.1, 3600.0));
  app.add_option("--node-timeout", opt.node_timeout_s, "seconds without a report before a node counts as gone")
      ->check(CLI::Range(0.1, 3600.0));
  app.add_flag("--progress", opt.progress, "live progress on stderr");
  app.add_flag("--clean-shm", clean_shm, "first remove what a session killed hard left in /dev/shm (start the plant before the others)");
  app.add_flag("--realtime", opt.realtime, "tick at 1 kHz by the wall clock (the executives run --realtime too)");
  hilnode::add_wire_options(app, wires);
  if (const auto rc = hilnode::parse_command_line(app, argc, argv)) return *rc;
  if (*seed_opt) opt.seed = seed;
  opt.stop = &hilnode::install_stop_signals();
  return hilnode::guarded_main("sphere_plant", [&] {
    if (clean_shm) {  // what a run killed hard left (shm_cleanup.hpp); sphere_hil does it before it starts anyone
      const hilnode::ShmCleanup cleaned = hilnode::clean_stale_shm();
      if (!cleaned.removed.empty())
        fmt::print(stderr, "sphere_plant: removed {} stale Fast DDS files from /dev/shm\n", cleaned.removed.size());
    }
    hil::Participant participant(wires.participant("sphere_plant", "plant"));
    opt.transport = wires.transport;
    const sim::SimSummary s = hilnode::run_plant(participant, opt);
    for (const std::string& f : s.failures) fmt::print(stderr, "sphere_plant: {}\n", f);
    fmt::print(stderr, "sphere_plant: {:.1f} s flown in {:.2f} s wall ({:.0f}x real time)\n", s.sim_seconds,
               s.wall_seconds, s.speedup);
    for (const auto& r : s.raw_logs)
      fmt::print(stderr, "sphere_plant: raw log {}: {} truth records, {} dropped\n", r.path, r.written, r.dropped);
    if (hilnode::stop_signal() != 0) return 128 + hilnode::stop_signal();
    return s.exit_code;
  });
}
