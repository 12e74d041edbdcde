// One topic of one node, received into a fixed ring: a Fast DDS listener thread pushes every
// sample that passes the checks below and rings the process's doorbell; the main loop peeks and
// pops in order. Nothing is allocated per sample (the ring is sized at construction).
//
// Checks (a rogue or broken publisher is counted and dropped, never trusted): the
// sample must name this inbox's node, carry the next seq of its writer (1, 2, ...; the first one
// taken may be up to kFirstSeqWindow, after samples sent before this reader was there) and be one the
// hardware could produce (hil::from_wire); anything else is dropped and counted as rejected (a
// jump also as a gap). A sample the wire really lost therefore stalls the lockstep, which the
// plant reports after its node timeout. (A rogue that guesses the next seq is only kept out by
// DDS Security's access control.)
#pragma once

#include <atomic>
#include <cstdint>

#include <type_traits>

#include "doorbell.hpp"
#include "latency.hpp"
#include "spheres/hil/convert.hpp"
#include "spheres/hil/participant.hpp"
#include "spheres/util/spsc_ring.hpp"

namespace spheres::hilnode {

template <hil::Stream S, std::size_t N>
class Inbox {
 public:
  using Type = hil::StreamType_t<S>;

  Inbox(hil::Participant& participant, int node, Doorbell& bell, const hil::TopicQos& qos = hil::default_qos(S))
      : node_(node), bell_(bell), reader_(participant, node, [this](const Type& s) { on_sample(s); }, qos) {}

  const Type* peek() const { return ring_.peek(); }
  bool pop(Type& out) { return ring_.pop(out); }
  bool empty() const { return ring_.empty(); }
  /// seq of the last sample accepted (0: none yet).
  std::uint32_t last_seq() const { return last_seq_.load(std::memory_order_acquire); }
  std::uint64_t rejected() const { return rejected_.load(std::memory_order_relaxed); }
  std::uint64_t gaps() const { return gaps_.load(std::memory_order_relaxed); }
  std::uint64_t overflows() const { return overflows_.load(std::memory_order_relaxed); }
  hil::Reader<S>& reader() { return reader_; }
  const hil::Reader<S>& reader() const { return reader_; }
  /// A writer that starts again at seq 1 (a restarted node rejoining) is accepted as a new
  /// incarnation instead of being rejected as a repeat (counted in restarts()).
  void allow_restart(bool on) { allow_restart_.store(on); }
  std::uint64_t restarts() const { return restarts_.load(std::memory_order_relaxed); }
  /// Real time: time every accepted sample carrying wall_ns from its writer to here (set before
  /// samples flow).
  void set_latency(LatencyHistogram* h) { latency_.store(h); }

 private:
  void on_sample(const Type& s) {
    std::uint32_t last = last_seq_.load(std::memory_order_relaxed);
    if (s.sphere() == node_ && s.seq() == 1 && last >= 1 && allow_restart_.load(std::memory_order_relaxed)) {
      restarts_.fetch_add(1, std::memory_order_relaxed);
      last = 0;
    }
    // Only the writer's next sample is taken: a repeat, an older one or a jump (a rogue writer
    // with a large seq would otherwise shut out the real one) is dropped and counted; so is a
    // sample no hardware could produce (from_wire refuses it) - before it consumes a seq.
    // The first sample taken may come after a few this reader missed (a data-sharing reader
    // starts at its writer's newest sample: a node's first report can be lost, and it repeats it).
    const bool next = last == 0 ? s.seq() >= 1 && s.seq() <= kFirstSeqWindow : s.seq() == last + 1;
    if (s.sphere() != node_ || !next || !plausible(s)) {
      if (s.sphere() == node_ && s.seq() > last + 1) gaps_.fetch_add(1, std::memory_order_relaxed);
      rejected_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    if (!ring_.push(s)) {
      overflows_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    last_seq_.store(s.seq(), std::memory_order_release);
    if constexpr (kHasWallNs) {
      LatencyHistogram* h = latency_.load(std::memory_order_relaxed);
      if (h && s.wall_ns() > 0) h->add_ns(monotonic_ns() - s.wall_ns());
    }
    bell_.ring();
  }

  static constexpr std::uint32_t kFirstSeqWindow = 1024;
  static bool plausible(const Type& s) {
    if constexpr (std::is_same_v<Type, hil::wire::ImuSample>) {
      hal::ImuSample h;
      return hil::from_wire(s, h);
    } else if constexpr (std::is_same_v<Type, hil::wire::IrEvent>) {
      hal::IrEvent h;
      return hil::from_wire(s, h);
    } else if constexpr (std::is_same_v<Type, hil::wire::TofFrame>) {
      static thread_local hal::TofFrame h;  // 1.6 kB, per DDS thread, made once
      return hil::from_wire(s, h);
    } else if constexpr (std::is_same_v<Type, hil::wire::ValveCommand>) {
      hal::ValveCommand h;
      return s.cancel() || hil::from_wire(s, h);
    } else if constexpr (std::is_same_v<Type, hil::wire::RadioPacket>) {
      hal::RadioPacket h;
      return hil::from_wire(s, h);
    } else {
      return s.seq() > 0;
    }
  }
  static constexpr bool kHasWallNs =
      std::is_same_v<Type, hil::wire::ValveCommand> || std::is_same_v<Type, hil::wire::RadioPacket> ||
      std::is_same_v<Type, hil::wire::ImuSample> || std::is_same_v<Type, hil::wire::TofFrame>;
  const int node_;
  Doorbell& bell_;
  std::atomic<LatencyHistogram*> latency_{nullptr};
  std::atomic<bool> allow_restart_{false};
  std::atomic<std::uint64_t> restarts_{0};
  util::SpscRing<Type, N> ring_;
  std::atomic<std::uint32_t> last_seq_{0};
  std::atomic<std::uint64_t> rejected_{0}, gaps_{0}, overflows_{0};
  hil::Reader<S> reader_;  // last: it delivers as soon as it exists, and goes first
};

/// A writer that numbers its samples (seq 1, 2, ...) and stamps the node.
template <hil::Stream S>
class Outbox {
 public:
  using Type = hil::StreamType_t<S>;
  Outbox(hil::Participant& participant, int node, const hil::TopicQos& qos = hil::default_qos(S))
      : node_(node), writer_(participant, node, qos) {}
  /// Sets sphere and seq, then writes; false when DDS refused the sample (counted).
  bool write(Type& sample) {
    sample.sphere(static_cast<std::uint8_t>(node_));
    sample.seq(++seq_);
    const bool ok = writer_.write(sample);
    if (!ok) ++failed_;
    return ok;
  }
  std::uint32_t seq() const { return seq_; }
  std::uint64_t failed() const { return failed_; }
  hil::Writer<S>& writer() { return writer_; }

 private:
  int node_;
  std::uint32_t seq_ = 0;
  std::uint64_t failed_ = 0;
  hil::Writer<S> writer_;
};

}  // namespace spheres::hilnode
