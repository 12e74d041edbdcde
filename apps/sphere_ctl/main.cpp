// sphere_ctl: the laptop control panel of Section 5.2 on the HIL wires (docs/DESIGN.md §7).
//   sphere_ctl [--domain D] [--transport shm|udp]
//       the panel (panel.hpp) of a real-time session: type on, enable, begin T, abort, off [N];
//       a live status line per sphere every second.
//   sphere_ctl --script TABLE [--realtime] [--domain D] [--transport shm|udp]
//       plays the table's ground script in lockstep with sphere_plant (what sphere_hil runs), or
//       in real time.
// Exit codes: 0 the run ended, 1 the plant vanished, 2 bad input, 130/143 stopped by a signal.
#include <cstdio>
#include <exception>

#include <fmt/core.h>

#include <iostream>

#include "ground_link.hpp"
#include "simulation.hpp"
#include "spheres/sci/plan_checks.hpp"
#include "panel.hpp"
#include "node_options.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/executive/flight_software.hpp"

int main(int argc, char** argv) {
  using namespace spheres;
  CLI::App app{"the test bed's control panel (Section 5.2) on the HIL wires", "sphere_ctl"};
  std::string script;
  double wait_peers = 20.0;
  double node_timeout = 30.0;
  bool realtime = false;
  hilnode::WireOptions wires;
  app.add_option("--script", script, "play this maneuver table's ground script (else: the interactive panel)")
      ->check(CLI::ExistingFile);
  app.add_flag("--realtime", realtime, "play the script in real time (sphere_plant --realtime)");
  app.add_option("--wait-peers", wait_peers, "seconds to wait for sphere_plant at start, and for the sphere a command names")->check(CLI::Range(0.1, 3600.0));
  app.add_option("--node-timeout", node_timeout, "seconds sphere_plant may make no progress before the run counts as hung")
      ->check(CLI::Range(1.0, 3600.0));
  hilnode::add_wire_options(app, wires);
  if (const auto rc = hilnode::parse_command_line(app, argc, argv)) return *rc;
  const std::atomic<bool>& stop = hilnode::install_stop_signals();
  return hilnode::guarded_main("sphere_ctl", [&] {
    if (script.empty()) {
      hil::Participant participant(wires.participant("sphere_ctl panel", "ground"));
      const int rc = hilnode::run_panel(participant, std::cin, stop, wait_peers);
      return stop.load() ? 128 + hilnode::stop_signal() : rc;
    }
    const config::Node root = config::Node::load_file(script);
    exec::FlightSoftware flight(root);
    sci::check_ground_script(flight.plan(), sim::read_run_limits(root).duration_limit);  // as sphere_sim run checks it
    hil::Participant participant(wires.participant("sphere_ctl", "ground"));
    hilnode::GroundLink link(participant, realtime);
    link.set_progress_timeout(std::chrono::milliseconds(static_cast<long long>(node_timeout * 1000.0)));
    exec::GroundStation station(flight.plan().ground(), link, flight.plan().participants());
    if (!link.wait_plant(std::chrono::milliseconds(static_cast<long long>(wait_peers * 1000.0)))) {
      return hilnode::bad_environment("sphere_ctl", fmt::format("no sphere_plant on domain {} within {} s", wires.domain, wait_peers));
    }
    std::string error;
    if (!(realtime ? link.play_realtime(station, stop, error) : link.play(station, stop, error))) {
      if (stop.load()) return 128 + hilnode::stop_signal();
      fmt::print(stderr, "sphere_ctl: {}\n", error);
      return 1;
    }
    link.wait_plant_gone(std::chrono::seconds(10));
    return 0;
  });
}
