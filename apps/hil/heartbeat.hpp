// A node's heartbeat (docs/DESIGN.md §7): a normal-priority thread writes the node's
// heartbeat every kHeartbeatPeriodMs on a MANUAL_BY_TOPIC writer with a kHeartbeatLeaseMs lease, so
// the other nodes learn within the lease that this one is gone (Debian's Fast DDS 2.9.1 reports
// AUTOMATIC and MANUAL_BY_PARTICIPANT liveliness only after about 20 s: MACHINE.md).
#pragma once

#include <atomic>
#include <chrono>
#include <thread>

#include "inbox.hpp"
#include "latency.hpp"

namespace spheres::hilnode {

/// Lockstep: a heartbeat older than this counts as lapsed (PeerWatch).
constexpr std::int32_t kLockstepLeaseMs = 2000;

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

/// Another node's heartbeat. Alive while its newest heartbeat is younger than the lease (300 ms,
/// three periods), judged from the arrival times of the samples themselves: Fast DDS 2.9.1's
/// liveliness status, even MANUAL_BY_TOPIC, took 0.3-1.1 s to report a killed writer here with
/// several readers on the topic, the samples' age never more than the lease plus one period.
/// gone() is true once it was alive and is not.
class PeerWatch {
 public:
  /// `lease_ms`: the age at which a heartbeat counts as lapsed. Real time uses the 300 ms lease; a
  /// lockstep session, whose processes are busy on every core by design (and slower still under
  /// the sanitizers), kLockstepLeaseMs, so that a starved heartbeat thread is not taken for a death.
  explicit PeerWatch(hil::Participant& participant, int node, std::int32_t lease_ms = hil::kHeartbeatLeaseMs)
      : lease_ns_(static_cast<std::int64_t>(lease_ms) * 1000000LL),
        reader_(participant, node, [this](const hil::wire::Heartbeat& h) {
          onboard_ms_.store(h.onboard_ms(), std::memory_order_relaxed);
          last_ns_.store(monotonic_ns(), std::memory_order_release);
        }) {}
  bool alive() const {
    const std::int64_t last = last_ns_.load(std::memory_order_acquire);
    return last != 0 && monotonic_ns() - last <= lease_ns_;
  }
  bool gone() {
    const bool a = alive();
    seen_ = seen_ || a;
    return seen_ && !a;
  }
  /// Forget the past: a node that rejoins is watched afresh.
  void reset() { seen_ = false; }
  /// The time stamp of the newest heartbeat (the plant's: its tick, so a lockstep node can tell a
  /// plant that has no work for it from one that stopped making progress); -1 before the first.
  std::int64_t onboard_ms() const { return onboard_ms_.load(std::memory_order_relaxed); }

 private:
  std::int64_t lease_ns_;
  std::atomic<std::int64_t> last_ns_{0};
  std::atomic<std::int64_t> onboard_ms_{-1};
  bool seen_ = false;
  hil::Reader<hil::Stream::heartbeat> reader_;  // last: delivers as soon as it exists
};

}  // namespace spheres::hilnode
