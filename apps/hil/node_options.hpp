// What every HIL process (sphere_plant, sphere_exec, sphere_ctl, sphere_hil) shares on its command
// line: the DDS domain and transport (--domain, --transport shm|udp), for several hosts the
// interface and the other hosts (--interface ADDR, --peer ADDR..., udp only), and the
// SIGINT/SIGTERM flag.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "spheres/hil/participant.hpp"

namespace spheres::hilnode {

struct WireOptions {
  int domain = 0;
  std::string transport = "shm";
  std::string interface_address;   ///< --interface: this host's IPv4 address for the wires ("" = 127.0.0.1)
  std::vector<std::string> peers;  ///< --peer, repeatable: the other hosts' IPv4 addresses
  bool secure = false;             ///< --secure: DDS Security (spheres/hil/security.hpp)
  std::string security_dir;        ///< --security-dir, else $SPHERES_SECURITY_DIR: the set sphere_security made
  /// The participant of program `name` ("sphere_exec s2") with security identity `identity`
  /// ("plant", "s2", "ground"; used with --secure only).
  hil::ParticipantOptions participant(const std::string& name, const std::string& identity) const;
  /// The same options as command-line arguments, for a process that starts others:
  /// --domain D --transport T [--interface A] [--peer P]... [--secure --security-dir DIR]
  std::vector<std::string> args() const;
};

/// Whether --secure may come without a set: sphere_hil makes a fresh one for its session.
enum class SecuritySet : std::uint8_t { required, may_generate };

/// Adds --domain, --transport, --interface, --peer, --secure and --security-dir to `app`. Once
/// `app` is parsed, the options are checked as the participant will check them
/// (hil::make_participant_qos): --interface or --peer without --transport udp, --peer without
/// --interface, or an address that is not a unicast IPv4 address a.b.c.d is a CLI::ValidationError
/// naming the option and the value; so is --security-dir without --secure, and --secure without a
/// directory (unless `set` is may_generate). The set's files are checked when the participant is
/// made (its identity is known then).
void add_wire_options(CLI::App& app, WireOptions& o, SecuritySet set = SecuritySet::required);

/// Parses the command line: nothing when the program should go on, else its exit code (0 after
/// --help, 2 for a bad command line, CLI11's message printed).
std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv);

/// Installs SIGINT/SIGTERM handlers that only set the returned flag (async-signal-safe) and
/// ignores SIGPIPE. The flag is the one process-wide object here: a signal handler has no other
/// way to reach the program.
const std::atomic<bool>& install_stop_signals();
/// The signal that set the flag (0: none).
int stop_signal();

/// Under DDS Security a participant joins once its handshake with each peer is done. Fast DDS 2.9
/// resends a lost handshake message after 0.5 s, then 1, 2, 4, 8 s (hard-coded), and nodes were
/// seen not to join within 20 s (a restarted sphere_exec in real time; one of three executives, or
/// sphere_ctl, of a lockstep session starting together under load). A secured sphere_exec or
/// sphere_ctl not joined within this long starts over with a new participant (a new GUID, fresh
/// handshakes); a handshake that works takes 34-45 ms here.
inline constexpr std::chrono::milliseconds kSecureJoinAttempt{1500};

/// The exit codes of every spheres program (README, "Exit codes").
inline constexpr int kExitCompleted = 0;
inline constexpr int kExitNotFinished = 1;  ///< a test did not finish (or a peer vanished mid-run)
inline constexpr int kExitBadInput = 2;     ///< bad input or a bad environment; nothing half-ran

/// Runs a node's body under that contract: whatever it throws ends as one escaped line
/// "error: ..." and exit 2 (128 + N once signal N asked it to stop).
int guarded_main(const char* program, const std::function<int()>& body);
/// Prints "error: PROGRAM: message" (escaped, one line) and returns kExitBadInput.
int bad_environment(const std::string& program, const std::string& message);

/// Call once a peer has vanished (killed hard, crashed) and this node has done what that calls for
/// (closed its valves, said so): from then on a std::terminate ends the process with `code` and a
/// one-line note instead of an abort. Why: Fast DDS 2.9's shared-memory transport locks a port's
/// mutex (not a robust one) while it pushes to that port; a sender killed inside that region leaves
/// it locked, the receiver's own teardown then times out on it (1 s) and the exception escapes a
/// destructor (seen: sphere_plant killed with SIGKILL, an executive's exit 134 instead of 1, in
/// 1 of 7 runs of that test under load, 2 of 50 in another series). The node's files in /dev/shm are then left, like the dead peer's, for
/// the next start's clean_stale_shm. Process-wide, like the stop flag: a terminate handler has no
/// other way to know the program.
void exit_on_teardown_failure(const std::string& program, int code);

/// Call once a node's results are written (its files closed, summary.json whole): what is left is
/// deleting its DDS entities and participant, and that gets `seconds`; past them the node says so
/// in one line and exits with `code`, the code it would have had. Why: a secured sphere_plant was
/// seen spinning at full CPU in its teardown after writing its summary (Fast DDS 2.9.1, once in
/// about ten HIL series under load), holding its sphere_hil and the test that started it for
/// minutes. A watchdog thread, detached: a teardown that finishes in time simply exits.
void bound_teardown(const std::string& program, int code, double seconds);
inline constexpr double kTeardownSeconds = 20.0;  ///< what a node's teardown gets (it takes milliseconds)

}  // namespace spheres::hilnode
