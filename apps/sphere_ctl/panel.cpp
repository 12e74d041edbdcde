#include "panel.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <istream>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "ground_link.hpp"
#include "heartbeat.hpp"
#include "spheres/executive/radio_protocol.hpp"
#include "spheres/executive/telemetry.hpp"

namespace spheres::hilnode {
namespace {

constexpr std::uint8_t kEverySphere = 0x0E;  ///< radio mask of spheres 1..3

struct Command {
  sci::GroundCommandType type = sci::GroundCommandType::PowerOn;
  int test = 0;
  std::uint8_t to_mask = 0;
};

/// Parses one line; false (and `error`) for what the panel does not know.
bool parse(const std::string& line, Command& c, std::string& error, bool& status, bool& quit) {
  std::istringstream s(line);
  std::string word;
  s >> word;
  status = quit = false;
  if (word.empty()) return false;
  if (word == "quit" || word == "exit") return quit = true, false;
  if (word == "status") return status = true, false;
  if (word == "on") c.type = sci::GroundCommandType::PowerOn;
  else if (word == "enable") c.type = sci::GroundCommandType::Enable;
  else if (word == "abort") c.type = sci::GroundCommandType::Abort;
  else if (word == "off") c.type = sci::GroundCommandType::PowerOff;
  else if (word == "begin") {
    c.type = sci::GroundCommandType::BeginTest;
    if (!(s >> c.test) || c.test < 1 || c.test > 200) {
      error = "begin needs a test number 1-200";
      return false;
    }
  } else {
    error = "unknown command '" + word + "' (on, enable, begin T, abort, off [N]; status; quit)";
    return false;
  }
  int n = 0;
  if (s >> n) {
    if (n < 1 || n > hal::kMaxSpheres) {
      error = "sphere must be 1-3";
      return false;
    }
    c.to_mask = static_cast<std::uint8_t>(1U << n);
  } else {
    c.to_mask = kEverySphere;
  }
  return true;
}

const char* phase_of(int p) {
  return p <= static_cast<int>(exec::Phase::NullingVelocity) ? exec::phase_name(static_cast<exec::Phase>(p)) : "?";
}

}  // namespace

// How long after matching the plant the panel holds its first command (see run_panel) [ms].
constexpr long long kDiscoverySettleMs = 500;

int run_panel(hil::Participant& participant, std::istream& in, const std::atomic<bool>& stop, double wait_peers_s) {
  GroundLink link(participant, true);
  std::array<std::unique_ptr<hil::Reader<hil::Stream::status>>, hal::kMaxSpheres + 1> status{};
  std::array<std::unique_ptr<PeerWatch>, hal::kMaxSpheres + 1> alive{};
  for (int k = 1; k <= hal::kMaxSpheres; ++k) {
    status[static_cast<std::size_t>(k)] = std::make_unique<hil::Reader<hil::Stream::status>>(participant, k);
    alive[static_cast<std::size_t>(k)] = std::make_unique<PeerWatch>(participant, k);
  }
  if (!link.wait_plant(std::chrono::milliseconds(static_cast<long long>(wait_peers_s * 1000.0)))) {
    std::fprintf(stderr, "sphere_ctl: no sphere_plant within %.0f s\n", wait_peers_s);
    return 1;
  }
  // Matching is seen from each side on its own: this panel has matched the plant's reader of its
  // commands, but the plant may not have matched this writer yet, and a volatile reliable reader
  // that matches a writer late never gets what it sent before. A command sent at once was lost
  // that way (the plant's sphere stayed off, about one session in tens under load), so the first
  // command waits until discovery has had time to settle both ways.
  const auto first_send_at = std::chrono::steady_clock::now() + std::chrono::milliseconds(kDiscoverySettleMs);
  // The ground node of a real-time session: the plant's start grant gives the time.
  std::mutex mutex;
  std::atomic<bool> done{false};
  std::atomic<int> result{0};
  std::array<hil::wire::Status, hal::kMaxSpheres + 1> last{};
  std::array<bool, hal::kMaxSpheres + 1> have{};
  auto take_status = [&] {  // call with `mutex` held
    for (int k = 1; k <= hal::kMaxSpheres; ++k) {
      const auto i = static_cast<std::size_t>(k);
      hil::wire::Status st;
      while (status[i]->take_one(st)) {
        last[i] = st;
        have[i] = true;
      }
    }
  };
  // A command goes to spheres that fly: wait (up to wait_peers_s) until each sphere it names is
  // alive and has reported its status; commands typed (or piped) before that would be lost.
  auto wait_named = [&](std::uint8_t to_mask) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long long>(wait_peers_s * 1000.0));
    for (;;) {
      int missing = 0, flying = 0;
      {
        std::lock_guard<std::mutex> lock(mutex);
        take_status();
        for (int k = 1; k <= hal::kMaxSpheres; ++k) {
          const auto i = static_cast<std::size_t>(k);
          const bool up = have[i] && alive[i]->alive();
          flying += up ? 1 : 0;
          if ((to_mask & hal::sphere_mask(k)) && !up) missing = k;
        }
      }
      if (to_mask == kEverySphere && flying > 0) missing = 0;  // a broadcast goes to whoever flies
      if (missing == 0 && std::chrono::steady_clock::now() >= first_send_at) return 0;
      if (std::chrono::steady_clock::now() >= until || done.load() || stop.load()) return missing;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  };
  auto print_status = [&] {
    std::lock_guard<std::mutex> lock(mutex);
    take_status();
    for (int k = 1; k <= hal::kMaxSpheres; ++k) {
      const auto i = static_cast<std::size_t>(k);
      if (!have[i] && !alive[i]->alive()) continue;
      const hil::wire::Status& s = last[i];
      std::printf("sphere %d: %-5s phase %-16s test %d maneuver %d err %.3f m propellant %s battery %s\n", k,
                  alive[i]->alive() ? "alive" : "DEAD", have[i] ? phase_of(s.phase()) : "-", s.test(), s.maneuver(),
                  s.position_error(), s.propellant_fraction() < 0 ? "n/a" : std::to_string(s.propellant_fraction()).c_str(),
                  s.battery_fraction() < 0 ? "n/a" : std::to_string(s.battery_fraction()).c_str());
    }
    std::fflush(stdout);
  };

  // The schedule is empty: every command is typed. play_realtime keeps the ground node's part of
  // the session (ready report, time, end of run) on its own thread.
  exec::GroundStation station({}, link, 0x0E);
  std::thread ground([&] {
    std::string error;
    if (!link.play_realtime(station, stop, error)) {
      if (!error.empty()) std::fprintf(stderr, "sphere_ctl: %s\n", error.c_str());
      result.store(1);
    }
    done.store(true);
  });
  std::thread ticker([&] {
    while (!done.load() && !stop.load()) {
      for (int i = 0; i < 20 && !done.load() && !stop.load(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (!done.load()) print_status();
    }
  });
  std::string line;
  bool quit_now = false;
  while (!done.load() && !stop.load() && std::getline(in, line)) {
    Command c;
    std::string error;
    bool want_status = false, quit = false;
    if (!parse(line, c, error, want_status, quit)) {
      if (quit) {
        quit_now = true;
        break;
      }
      if (want_status) print_status();
      else if (!error.empty()) std::fprintf(stderr, "sphere_ctl: %s\n", error.c_str());
      continue;
    }
    if (const int missing = wait_named(c.to_mask)) {
      std::fprintf(stderr, "sphere_ctl: sphere %d is not flying (no status within %.0f s): '%s' not sent\n", missing,
                   wait_peers_s, line.c_str());
      continue;
    }
    const exec::Message m = exec::ground_message(c.type, c.test, static_cast<std::int32_t>(link.now_ms()));
    hal::RadioPacket p;
    p.channel = hal::Channel::STL;
    p.to_mask = c.to_mask;
    exec::encode(m, p);
    if (!link.send(p)) std::fprintf(stderr, "sphere_ctl: the command could not be sent\n");
    else std::printf("sent: %s\n", line.c_str());
    std::fflush(stdout);
  }
  // `quit` leaves now (the session goes on without a ground); at the end of its input (commands
  // piped in) the panel keeps watching until the run ends.
  if (quit_now) link.leave();
  while (!done.load() && !stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ground.join();
  ticker.join();
  return result.load();
}

}  // namespace spheres::hilnode
