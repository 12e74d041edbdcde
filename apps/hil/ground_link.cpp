#include "ground_link.hpp"

#include <algorithm>
#include <cmath>
#include <thread>

#include "latency.hpp"

#include "spheres/hil/convert.hpp"

namespace spheres::hilnode {

GroundLink::GroundLink(hil::Participant& participant, bool realtime)
    : grants_(participant, hil::kGround, bell_),
      radio_rx_(participant, hil::kGround, bell_),
      radio_tx_(participant, hil::kGround),
      report_(participant, hil::kGround),
      plant_(participant, hil::kPlant, realtime ? hil::kHeartbeatLeaseMs : kLockstepLeaseMs) {}

bool GroundLink::send(const hal::RadioPacket& packet) {
  hal::RadioPacket p = packet;
  p.from = 0;
  if (!hil::to_wire(p, hil::Stamp{0, 0, now_.load()}, sample_)) return false;
  return radio_tx_.write(sample_);
}

bool GroundLink::wait_plant(std::chrono::milliseconds timeout) {
  return grants_.reader().wait_matched(1, timeout) && radio_rx_.reader().wait_matched(1, timeout) &&
         radio_tx_.writer().wait_matched(1, timeout) && report_.writer().wait_matched(1, timeout);
}

bool GroundLink::wait_plant_gone(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (grants_.reader().matched() > 0) {
    if (std::chrono::steady_clock::now() >= until) return false;
    bell_.wait_for(std::chrono::microseconds(10000));
  }
  return true;
}

void GroundLink::report(hal::Millis next, bool last) {
  hil::wire::Report r;
  r.reached_ms(now_.load());
  r.next_ms(next);
  r.wake_until_ms(now_.load());
  r.radio_seq(radio_tx_.seq());
  r.done(true);
  r.last(last);
  report_.write(r);
}

bool GroundLink::play(exec::GroundStation& station, const std::atomic<bool>& stop, std::string& error) {
  // The first ms whose test-bed time (ms * 1e-3, as the plant counts it) reaches the next command.
  auto next_ms = [&]() -> hal::Millis {
    const double at = station.next_due();
    if (!std::isfinite(at)) return hil::kNoNextAction;
    hal::Millis t = std::max<hal::Millis>(now_.load() + 1, static_cast<hal::Millis>(std::floor(at * 1000.0)) - 2);
    while (!(at <= static_cast<double>(t) * 1e-3 + 1e-9)) ++t;
    return t;
  };
  hil::wire::Grant pending;
  bool have = false;
  auto quiet = std::chrono::steady_clock::now();
  std::int64_t plant_seen_ms = -1;
  report(next_ms(), false);
  for (;;) {
    hil::wire::Grant g;
    while (grants_.pop(g)) {
      pending = g;
      have = true;
    }
    if (have && pending.grant_until_ms() >= now_.load() && radio_rx_.last_seq() >= pending.radio_seq()) {
      have = false;
      quiet = std::chrono::steady_clock::now();
      while (now_.load() < pending.grant_until_ms()) {
        ++now_;
        hil::wire::RadioPacket w;
        while (const auto* front = radio_rx_.peek()) {
          if (front->stamp_ms() > now_.load()) break;
          radio_rx_.pop(w);
          hal::RadioPacket p;
          if (hil::from_wire(w, p)) station.on_radio(p);
        }
        station.tick(static_cast<double>(now_.load()) * 1e-3);
      }
      if (pending.end_of_run()) {
        report(hil::kNoNextAction, true);
        return true;
      }
      report(next_ms(), false);
      continue;
    }
    if (stop.load()) return false;
    if (plant_.gone()) {
      error = "sphere_plant vanished (its heartbeat lapsed)";
      return false;
    }
    if (bell_.wait_for(std::chrono::milliseconds(100))) continue;
    if (now_.load() == 0) report(next_ms(), false);  // the first report may have preceded the plant's reader (exec_link.cpp)
    // No grant is no fault while the plant flies on without the ground (nothing scripted until
    // later): only a plant whose time stood still for 30 s is.
    if (const std::int64_t plant_ms = plant_.onboard_ms(); plant_ms != plant_seen_ms) {
      plant_seen_ms = plant_ms;
      quiet = std::chrono::steady_clock::now();
    }
    if (std::chrono::steady_clock::now() - quiet > progress_timeout_) {
      error = "sphere_plant made no progress for " + std::to_string(progress_timeout_.count() / 1000) +
              " s (its time stayed at " + std::to_string(plant_seen_ms) + " ms) and sent no grant";
      return false;
    }
  }
}

bool GroundLink::play_realtime(exec::GroundStation& station, const std::atomic<bool>& stop, std::string& error) {
  std::int64_t epoch = 0;
  const auto start_wait = std::chrono::steady_clock::now();
  while (epoch == 0) {
    if (leaving_.load()) return true;
    hil::wire::Grant g;
    while (grants_.pop(g))
      if (g.epoch_ns() != 0) epoch = g.epoch_ns();
    if (epoch != 0) break;
    if (stop.load()) return false;
    report(hil::kNoNextAction, false);  // ready (repeated: the first may precede the plant's reader)
    bell_.wait_for(std::chrono::milliseconds(100));
    if (std::chrono::steady_clock::now() - start_wait > std::chrono::seconds(30)) {
      error = "the plant did not start the run within 30 s";
      return false;
    }
  }
  for (;;) {
    hil::wire::Grant g;
    bool end = false;
    while (grants_.pop(g)) end = end || g.end_of_run();
    if (end || leaving_.load()) {
      report(hil::kNoNextAction, true);
      return true;
    }
    if (stop.load()) return false;
    hil::wire::RadioPacket w;
    while (radio_rx_.pop(w)) {
      hal::RadioPacket p;
      if (hil::from_wire(w, p)) station.on_radio(p);
    }
    now_.store(std::max<hal::Millis>(0, (monotonic_ns() - epoch) / 1000000LL));
    station.tick(static_cast<double>(now_.load()) * 1e-3);
    bell_.wait_for(std::chrono::milliseconds(1));
    if (plant_.gone()) {
      error = "sphere_plant vanished (its heartbeat lapsed)";
      return false;
    }
  }
}

}  // namespace spheres::hilnode
