// What every HIL process (sphere_plant, sphere_exec, sphere_ctl, sphere_hil) shares on its command
// line: the DDS domain and transport (--domain, --transport shm|udp), and the SIGINT/SIGTERM flag.
#pragma once

#include <atomic>
#include <string>

#include <CLI/CLI.hpp>

#include "spheres/hil/participant.hpp"

namespace spheres::hilnode {

struct WireOptions {
  int domain = 0;
  std::string transport = "shm";
  hil::ParticipantOptions participant(const std::string& name) const;
};

/// Adds --domain and --transport to `app`.
void add_wire_options(CLI::App& app, WireOptions& o);

/// Installs SIGINT/SIGTERM handlers that only set the returned flag (async-signal-safe) and
/// ignores SIGPIPE. The flag is the one process-wide object here: a signal handler has no other
/// way to reach the program.
const std::atomic<bool>& install_stop_signals();
/// The signal that set the flag (0: none).
int stop_signal();

}  // namespace spheres::hilnode
