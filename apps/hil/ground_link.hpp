// The ground's radio on the wires (sphere_ctl): the laptop is node 0 of the plant's radio model
// (Section 5.2; docs/DESIGN.md §7), so its commands travel as STL packets through the same channel
// model as in sphere_sim. Scripted (lockstep), the ground is synchronised like a sphere: it runs
// its schedule up to each grant and reports the next instant it will send.
#pragma once

#include <atomic>
#include <chrono>

#include "heartbeat.hpp"
#include "inbox.hpp"
#include "spheres/executive/ground_station.hpp"

namespace spheres::hilnode {

class GroundLink final : public exec::GroundLink {
 public:
  /// `realtime`: watch the plant's heartbeat with the real-time lease, else the lockstep one.
  explicit GroundLink(hil::Participant& participant, bool realtime = false);
  bool send(const hal::RadioPacket& packet) override;

  bool wait_plant(std::chrono::milliseconds timeout);
  /// Plays `station`'s schedule in lockstep with the plant until the end of the run; false when
  /// stopped by `stop` or when the plant vanished (`error` says why).
  bool play(exec::GroundStation& station, const std::atomic<bool>& stop, std::string& error);
  /// The same in real time: waits for the plant's start grant (its epoch), then sends each
  /// command when the shared monotonic clock reaches it, until the plant ends the run.
  bool play_realtime(exec::GroundStation& station, const std::atomic<bool>& stop, std::string& error);
  bool wait_plant_gone(std::chrono::milliseconds timeout);
  /// How long the plant may make no progress (its heartbeat's tick stands still) while the ground
  /// waits for a grant before play() gives up.
  void set_progress_timeout(std::chrono::milliseconds t) { progress_timeout_ = t; }
  /// The session's time as this node last saw it [ms] (any thread).
  hal::Millis now_ms() const { return now_.load(); }
  /// Ends play_realtime() from another thread (a panel that quits): it sends its last report.
  void leave() { leaving_.store(true); }

 private:
  void report(hal::Millis next, bool last);
  Doorbell bell_;
  Inbox<hil::Stream::grant, 64> grants_;
  Inbox<hil::Stream::radio_rx, 256> radio_rx_;
  Outbox<hil::Stream::radio_tx> radio_tx_;
  Outbox<hil::Stream::report> report_;
  PeerWatch plant_;
  std::atomic<hal::Millis> now_{0};
  std::chrono::milliseconds progress_timeout_{30000};
  std::atomic<bool> leaving_{false};
  hil::wire::RadioPacket sample_{};
};

}  // namespace spheres::hilnode
