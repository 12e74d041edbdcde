// A node's heartbeat (DESIGN.md §7, issue 10 item 6): a normal-priority thread writes the node's
// heartbeat every kHeartbeatPeriodMs on a MANUAL_BY_TOPIC writer with a kHeartbeatLeaseMs lease, so
// the other nodes learn within the lease that this one is gone (Debian's Fast DDS 2.9.1 reports
// AUTOMATIC and MANUAL_BY_PARTICIPANT liveliness only after about 20 s: MACHINE.md).
#pragma once

#include <atomic>
#include <chrono>
#include <thread>

#include "inbox.hpp"

namespace spheres::hilnode {

class HeartbeatThread {
 public:
  /// `onboard_ms` (may be null) is read for each heartbeat's time stamp.
  HeartbeatThread(hil::Participant& participant, int node, const std::atomic<std::int64_t>* onboard_ms = nullptr)
      : out_(participant, node), onboard_(onboard_ms), thread_([this] { loop(); }) {}
  ~HeartbeatThread() {
    running_.store(false);
    thread_.join();
  }
  HeartbeatThread(const HeartbeatThread&) = delete;
  HeartbeatThread& operator=(const HeartbeatThread&) = delete;

 private:
  void loop() {
    hil::wire::Heartbeat h;
    auto next = std::chrono::steady_clock::now();
    while (running_.load()) {
      h.onboard_ms(onboard_ ? onboard_->load() : 0);
      out_.write(h);
      next += std::chrono::milliseconds(hil::kHeartbeatPeriodMs);
      while (running_.load() && std::chrono::steady_clock::now() < next)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  Outbox<hil::Stream::heartbeat> out_;
  const std::atomic<std::int64_t>* onboard_;
  std::atomic<bool> running_{true};
  std::thread thread_;  // last: starts once the writer exists
};

}  // namespace spheres::hilnode
