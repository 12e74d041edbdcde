// RF channels STS and STL of the simulated sphere hardware (Section 2.1.1; docs/DESIGN.md §6).
// Model: a token ring among the participating nodes (init_comm of Section 4.3.10), a fixed
// capacity in bytes per second, a fixed latency, independent loss per destination, delivery in
// time order. Storage is preallocated: no heap allocation after construction.
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <type_traits>
#include <vector>

#include "spheres/config/yaml_node.hpp"
#include "spheres/hal/types.hpp"

namespace spheres::plant {

struct RadioChannelConfig {
  double latency = 0.002;        ///< [s] from end of transmission to delivery
  double bandwidth = 7200.0;     ///< [bytes/s] channel capacity
  double loss = 0.0;             ///< probability a packet is lost for one destination, [0, 1]
  double token_slot = 0.005;     ///< [s] each participant holds the token this long per round
  int header_bytes = 8;          ///< framing overhead added to every packet's payload length
  int queue_capacity = 64;       ///< packets waiting to be sent, per sender
};

/// Reads {latency, bandwidth, loss, token_slot, header_bytes, queue_capacity}; every key required.
RadioChannelConfig parse_radio_channel(const config::Node& node);

struct RadioCounters {
  std::uint64_t sent = 0;                     ///< packets accepted for transmission
  std::uint64_t rejected_queue_full = 0;      ///< send() refused: sender's queue full
  std::uint64_t rejected_not_participant = 0; ///< send() refused: sender not in the ring
  std::uint64_t rejected_malformed = 0;       ///< send() refused: bad length, sender, mask or channel
  std::uint64_t delivered = 0;                ///< packet copies handed to a destination
  std::uint64_t lost = 0;                     ///< packet copies lost (per destination)
  std::uint64_t bytes_sent = 0;               ///< payload + header bytes put on the air
};

/// One RF channel (STS or STL) shared by the ground station (node 0) and spheres 1..3.
///
/// Medium access is the token ring that init_comm sets up (Section 4.3.10 (init_comm token ring)):
/// the participants hold the token in ascending node order, token_slot seconds each, rounds
/// starting at t = 0. Because a sender only transmits while it holds the token, senders never
/// contend, so a packet's transmission interval is fixed the moment it is accepted: it starts at
/// the earliest time >= max(send time, end of the sender's previous transmission) at which the
/// sender holds the token and the whole air time (length + header_bytes) / bandwidth fits in the
/// rest of the slot (a packet longer than a slot starts at a slot start, so nothing starves). Every
/// destination copy arrives at end of transmission + latency and is lost independently with
/// probability `loss`; the loss draws are taken at send() from a std::mt19937_64 seeded with
/// `seed` (one draw per destination copy, ascending node order), so a run is reproducible.
///
/// A packet occupies one of its sender's queue_capacity places from send() until deliver_until()
/// has passed its arrival time (the plant calls deliver_until(t) before the sends of step t).
/// Not thread-safe: the plant's single stepping thread drives it. No heap allocation after the
/// constructor: each sender has a fixed ring of queue_capacity entries, and since a sender's
/// arrivals are in FIFO order, delivery is a merge of kNodes sorted rings.
class RadioChannel {
 public:
  static constexpr int kNodes = 4;  ///< node 0 = ground (laptop), 1..3 = spheres

  /// Throws std::invalid_argument when `cfg` is outside the ranges parse_radio_channel accepts.
  RadioChannel(hal::Channel id, const RadioChannelConfig& cfg, std::uint64_t seed);

  /// init_comm: bit k = node k takes part in the token ring (bits >= kNodes are ignored). Until it
  /// is called nobody takes part. Takes effect for packets sent afterwards; packets already
  /// accepted keep the schedule and destinations they were given.
  void set_participants(std::uint8_t mask);
  std::uint8_t participants() const { return participants_; }

  /// Queues `p` from node p.from at plant time `t_now` [s]. Returns false, and counts why, when the
  /// packet is malformed (length > kMaxPayload, from >= kNodes, to_mask bits >= kNodes, or
  /// p.channel is not this channel), the sender is not a participant, or the sender already has
  /// queue_capacity packets not yet fully delivered. Destinations are the bits of p.to_mask minus
  /// the sender and minus non-participants; a packet left with none is still put on the air.
  bool send(const hal::RadioPacket& p, double t_now);

  /// Hands every packet copy whose arrival time <= t_now to `deliver` in arrival-time order (ties:
  /// send order, then ascending destination node) and retires the packets. `deliver` is called as
  /// deliver(int dest_node, const hal::RadioPacket&, double t_arrival) if it accepts that, else as
  /// deliver(int dest_node, const hal::RadioPacket&). It may call send() (a reply goes into the
  /// queue behind), but not deliver_until(). Allocation-free.
  template <typename F>
  void deliver_until(double t_now, F&& deliver);

  /// Arrival time of the next copy still to be handed out or retired; +infinity when none.
  double next_arrival() const;
  /// Packets of node `node` accepted and not yet retired (0 <= node < kNodes).
  int pending(int node) const { return senders_[static_cast<std::size_t>(node)].count; }

  const RadioCounters& counters() const { return counters_; }
  const RadioChannelConfig& config() const { return cfg_; }
  hal::Channel id() const { return id_; }

 private:
  struct Entry {
    hal::RadioPacket packet;
    double arrival = 0.0;        ///< [s] end of transmission + latency, same for every copy
    std::uint64_t seq = 0;       ///< acceptance order over the whole channel, for ties
    std::uint8_t dest_mask = 0;  ///< destination copies
    std::uint8_t lost_mask = 0;  ///< subset of dest_mask that the loss draws removed
  };
  struct Sender {
    int head = 0;               ///< index of the oldest entry in this sender's ring
    int count = 0;              ///< entries in the ring
    double tx_end = 0.0;        ///< [s] end of this sender's latest transmission
  };

  Entry& slot(int node, int k) {
    return ring_[static_cast<std::size_t>(node * cfg_.queue_capacity + k)];
  }
  const Entry& slot(int node, int k) const {
    return ring_[static_cast<std::size_t>(node * cfg_.queue_capacity + k)];
  }
  /// Sender whose oldest packet arrives first, not later than t_now; -1 when none is due.
  int next_due(double t_now) const;
  void retire_front(int node);
  /// Start of transmission of a packet of `air` seconds from `node`, ready at t_ready.
  double transmission_start(int node, double t_ready, double air) const;
  double uniform01() { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }

  hal::Channel id_;
  RadioChannelConfig cfg_;
  std::mt19937_64 rng_;
  std::uint8_t participants_ = 0;
  std::uint64_t next_seq_ = 0;
  std::array<Sender, kNodes> senders_{};
  int queued_ = 0;  ///< packets in all rings: the plant asks every millisecond, and most find none
  std::vector<Entry> ring_;  ///< kNodes * queue_capacity entries, sized once in the constructor
  RadioCounters counters_;
};

template <typename F>
void RadioChannel::deliver_until(double t_now, F&& deliver) {
  for (int node = next_due(t_now); node >= 0; node = next_due(t_now)) {
    const Entry& e = slot(node, senders_[static_cast<std::size_t>(node)].head);
    for (int dest = 0; dest < kNodes; ++dest) {
      if (((e.dest_mask >> dest) & 1U) == 0U) continue;
      if ((e.lost_mask >> dest) & 1U) {
        ++counters_.lost;
        continue;
      }
      ++counters_.delivered;
      // The entry stays in the ring (and so keeps its place) until every copy has been handed
      // out, so a send() from inside `deliver` cannot overwrite it.
      if constexpr (std::is_invocable_v<F&, int, const hal::RadioPacket&, double>) {
        deliver(dest, e.packet, e.arrival);
      } else {
        deliver(dest, e.packet);
      }
    }
    retire_front(node);
  }
}

}  // namespace spheres::plant
