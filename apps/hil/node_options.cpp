#include "node_options.hpp"

#include <csignal>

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

}  // namespace

hil::ParticipantOptions WireOptions::participant(const std::string& name) const {
  hil::ParticipantOptions p;
  p.domain_id = domain;
  p.transport = transport == "udp" ? hil::Transport::udp : hil::Transport::shm;
  p.name = name;
  return p;
}

void add_wire_options(CLI::App& app, WireOptions& o) {
  app.add_option("--domain", o.domain, "DDS domain id (0-232): sessions on one machine differ here")
      ->check(CLI::Range(0, 232));
  app.add_option("--transport", o.transport, "shm (shared memory, one host) or udp (UDPv4 on 127.0.0.1)")
      ->check(CLI::IsMember({"shm", "udp"}));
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

}  // namespace spheres::hilnode
