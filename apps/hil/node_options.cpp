#include "node_options.hpp"

#include <array>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include <fmt/core.h>

#include "finite_options.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/util/run_directory.hpp"

namespace spheres::hilnode {
namespace {

std::atomic<bool>& stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}
std::atomic<int>& stop_number() {
  static std::atomic<int> n{0};
  return n;
}
extern "C" void on_stop_signal(int sig) {
  stop_number().store(sig);
  stop_flag().store(true);
}

/// What exit_on_teardown_failure set: the program's name and the exit code.
struct TeardownExit {
  std::array<char, 64> program{};
  std::atomic<int> code{kExitNotFinished};
};
TeardownExit& teardown_exit() {
  static TeardownExit t;
  return t;
}
[[noreturn]] void on_teardown_terminate() {
  std::string what = "std::terminate without an exception";
  if (const std::exception_ptr e = std::current_exception()) {
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      what = x.what();
    } catch (...) {
      what = "an exception that is not a std::exception";
    }
  }
  const TeardownExit& t = teardown_exit();
  const int code = t.code.load();
  std::fprintf(stderr, "%s: the DDS teardown failed after the peer vanished (%s): exiting %d\n", t.program.data(),
               config::one_line(what).c_str(), code);
  std::fflush(nullptr);
  std::_Exit(code);
}

}  // namespace

hil::ParticipantOptions WireOptions::participant(const std::string& name, const std::string& identity) const {
  hil::ParticipantOptions p;
  p.domain_id = domain;
  p.transport = transport == "udp" ? hil::Transport::udp : hil::Transport::shm;
  p.name = name;
  p.interface_address = interface_address;
  p.peers = peers;
  if (secure) p.security = {security_dir, identity};
  return p;
}

std::vector<std::string> WireOptions::args() const {
  std::vector<std::string> a = {"--domain", std::to_string(domain), "--transport", transport};
  if (!interface_address.empty()) a.insert(a.end(), {"--interface", interface_address});
  for (const std::string& p : peers) a.insert(a.end(), {"--peer", p});
  if (secure) {
    std::error_code ec;
    const auto dir = std::filesystem::absolute(security_dir, ec);  // the child may run elsewhere
    a.insert(a.end(), {"--secure", "--security-dir", ec ? security_dir : dir.string()});
  }
  return a;
}

void add_wire_options(CLI::App& app, WireOptions& o, SecuritySet set) {
  app.add_option("--domain", o.domain, "DDS domain id (0-232): sessions on one machine differ here")
      ->check(CLI::Range(0, 232));
  app.add_option("--transport", o.transport,
                 "shm (shared memory, one host) or udp (UDPv4 on 127.0.0.1, or on --interface)")
      ->check(CLI::IsMember({"shm", "udp"}));
  app.add_option("--interface", o.interface_address,
                 "several hosts (needs --transport udp): this host's IPv4 address to carry the wires instead of "
                 "127.0.0.1; unicast only, no multicast");
  app.add_option("--peer", o.peers,
                 "several hosts (needs --interface): another host's IPv4 address; repeat for each host")
      ->allow_extra_args(false);  // one address per --peer: a positional after it stays positional
  app.add_flag("--secure", o.secure,
               "DDS Security: authenticated participants, access control per topic, every sample encrypted "
               "(the set in --security-dir; apps/sphere_security/sphere_security makes one)");
  app.add_option("--security-dir", o.security_dir,
                 "with --secure: the set made by sphere_security DIR (default: $SPHERES_SECURITY_DIR" +
                     std::string(set == SecuritySet::may_generate ? "; neither: a fresh set for this session)" : ")"));
  // After parsing: the checks of the participant itself, as a command-line error (exit code 2).
  app.parse_complete_callback([&o, set] {
    if (!o.security_dir.empty() && !o.secure)
      throw CLI::ValidationError("--security-dir", "needs --secure");
    if (o.secure && o.security_dir.empty())
      if (const char* env = std::getenv("SPHERES_SECURITY_DIR")) o.security_dir = env;
    if (o.secure && o.security_dir.empty() && set == SecuritySet::required)
      throw CLI::ValidationError("--secure", "needs --security-dir DIR or SPHERES_SECURITY_DIR (make a set with: "
                                             "sphere_security DIR)");
    if (!o.interface_address.empty() && o.transport != "udp")
      throw CLI::ValidationError("--interface", "needs --transport udp (shared memory cannot leave this host)");
    if (!o.peers.empty() && o.interface_address.empty())
      throw CLI::ValidationError("--peer", "needs --interface (this host's address on the network to the peers)");
    try {
      hil::ParticipantOptions check = o.participant("check", "");
      check.security = {};  // the set is checked with the program's identity, by its participant
      hil::make_participant_qos(check);
    } catch (const std::invalid_argument& e) {
      throw CLI::ValidationError(o.interface_address.empty() ? "--peer" : "--interface/--peer", e.what());
    }
  });
}

std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
  cli::refuse_non_finite(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return std::nullopt;
}

const std::atomic<bool>& install_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  return stop_flag();
}

int stop_signal() { return stop_number().load(); }

int bad_environment(const std::string& program, const std::string& message) {
  fmt::print(stderr, "error: {}: {}\n", config::one_line(program), config::one_line(message));
  return kExitBadInput;
}

void exit_on_teardown_failure(const std::string& program, int code) {
  TeardownExit& t = teardown_exit();
  std::strncpy(t.program.data(), program.c_str(), t.program.size() - 1);
  t.code.store(code);
  std::set_terminate(on_teardown_terminate);
}

void bound_teardown(const std::string& program, int code, double seconds) {
  std::thread([program, code, seconds] {
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    fmt::print(stderr, "{}: its DDS teardown did not finish within {:g} s of the run's end; exiting with {}\n",
               config::one_line(program), seconds, code);
    std::fflush(stderr);
    std::_Exit(code);
  }).detach();
}

int guarded_main(const char* program, const std::function<int()>& body) {
  int rc = kExitBadInput;
  try {
    return body();
  } catch (const config::ConfigError& e) {  // already "file:line:column: key: message", escaped
    fmt::print(stderr, "error: {}\n", e.what());
  } catch (const util::RunDirectoryError& e) {  // names its option: "--out DIR: ..."
    fmt::print(stderr, "error: {}\n", config::one_line(e.what()));
  } catch (const std::exception& e) {
    rc = bad_environment(program, e.what());
  } catch (...) {
    rc = bad_environment(program, "stopped by an exception that is not a std::exception");
  }
  return stop_signal() != 0 ? 128 + stop_signal() : rc;
}

}  // namespace spheres::hilnode
