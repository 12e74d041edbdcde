// RF channels STS and STL (Section 2.1.1): token-ring medium access (Section 4.3.10 (init_comm
// token ring)), fixed bandwidth and latency, independent per-destination loss.
#include "spheres/plant/radio.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace spheres::plant {
namespace {

using config::Range;

// [s] A packet that exactly fills the rest of its slot must not be pushed to the next round by
// the rounding of k*round + i*slot + airtime; a nanosecond is far below any radio time scale and
// far above the rounding of plant times up to days.
constexpr double kFitTolerance = 1e-9;

// The node's position in the ascending-order ring, or -1 when it does not take part.
int ring_position(std::uint8_t participants, int node) {
  if (((participants >> node) & 1U) == 0U) return -1;
  int pos = 0;
  for (int k = 0; k < node; ++k) pos += (participants >> k) & 1;
  return pos;
}

int popcount4(std::uint8_t mask) {
  int n = 0;
  for (int k = 0; k < RadioChannel::kNodes; ++k) n += (mask >> k) & 1;
  return n;
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("RadioChannelConfig: " + what);
}

}  // namespace

RadioChannelConfig parse_radio_channel(const config::Node& n) {
  n.expect_keys({"latency", "bandwidth", "loss", "token_slot", "header_bytes", "queue_capacity"});
  RadioChannelConfig c;
  c.latency = n.at("latency").as_double(Range::closed(0.0, 10.0));
  c.bandwidth = n.at("bandwidth").as_double(Range{0.0, 1e9, false, true});
  c.loss = n.at("loss").as_double(Range::closed(0.0, 1.0));
  c.token_slot = n.at("token_slot").as_double(Range{0.0, 1.0, false, true});
  c.header_bytes = n.at("header_bytes").as_int(0, 1024);
  c.queue_capacity = n.at("queue_capacity").as_int(1, 4096);
  return c;
}

RadioChannel::RadioChannel(hal::Channel id, const RadioChannelConfig& cfg, std::uint64_t seed)
    : id_(id), cfg_(cfg), rng_(seed) {
  // Same ranges as parse_radio_channel, for configurations built in code.
  require(cfg.latency >= 0.0 && cfg.latency <= 10.0, "latency must be in [0, 10] s");
  require(cfg.bandwidth > 0.0 && cfg.bandwidth <= 1e9, "bandwidth must be in (0, 1e9] bytes/s");
  require(cfg.loss >= 0.0 && cfg.loss <= 1.0, "loss must be in [0, 1]");
  require(cfg.token_slot > 0.0 && cfg.token_slot <= 1.0, "token_slot must be in (0, 1] s");
  require(cfg.header_bytes >= 0 && cfg.header_bytes <= 1024, "header_bytes must be in [0, 1024]");
  require(cfg.queue_capacity >= 1 && cfg.queue_capacity <= 4096, "queue_capacity must be in [1, 4096]");
  // The only allocation: every packet the channel can ever hold at once.
  ring_.resize(static_cast<std::size_t>(kNodes * cfg_.queue_capacity));
}

void RadioChannel::set_participants(std::uint8_t mask) {
  participants_ = static_cast<std::uint8_t>(mask & ((1U << kNodes) - 1U));
}

double RadioChannel::transmission_start(int node, double t_ready, double air) const {
  const double slot_len = cfg_.token_slot;
  const double round = popcount4(participants_) * slot_len;
  const double offset = ring_position(participants_, node) * slot_len;  // slot start within a round
  // Round whose slot of this node contains t_ready (or the first one, before t = offset).
  double k = std::floor((t_ready - offset) / round);
  if (k < 0.0) k = 0.0;
  // At most two steps: to the next slot when t_ready has passed this one or the packet does not
  // fit in what is left of it. The loop also absorbs an off-by-one of the floor() above.
  for (;; k += 1.0) {
    const double slot_start = k * round + offset;
    const double slot_end = slot_start + slot_len;
    const double start = std::fmax(t_ready, slot_start);
    if (start >= slot_end) continue;
    if (air <= slot_len) {
      if (start + air <= slot_end + kFitTolerance) return start;
    } else if (start <= slot_start + kFitTolerance) {
      return start;  // longer than any slot: it may only begin at a slot start
    }
  }
}

bool RadioChannel::send(const hal::RadioPacket& p, double t_now) {
  if (p.length > hal::RadioPacket::kMaxPayload || p.from >= kNodes || (p.to_mask >> kNodes) != 0U ||
      p.channel != id_) {
    ++counters_.rejected_malformed;
    return false;
  }
  const int node = p.from;
  if (((participants_ >> node) & 1U) == 0U) {
    ++counters_.rejected_not_participant;
    return false;
  }
  Sender& s = senders_[static_cast<std::size_t>(node)];
  if (s.count >= cfg_.queue_capacity) {
    ++counters_.rejected_queue_full;
    return false;
  }

  const int bytes = p.length + cfg_.header_bytes;
  const double air = bytes / cfg_.bandwidth;
  const double start = transmission_start(node, std::fmax(t_now, s.tx_end), air);
  s.tx_end = start + air;

  Entry& e = slot(node, (s.head + s.count) % cfg_.queue_capacity);
  e.packet = p;
  e.arrival = s.tx_end + cfg_.latency;
  e.seq = next_seq_++;
  e.dest_mask = static_cast<std::uint8_t>(p.to_mask & participants_ & ~(1U << node));
  e.lost_mask = 0;
  for (int dest = 0; dest < kNodes; ++dest) {
    if (((e.dest_mask >> dest) & 1U) == 0U) continue;
    // One draw per copy even when loss is 0 or 1, so the draw sequence depends on the traffic only.
    if (uniform01() < cfg_.loss) e.lost_mask = static_cast<std::uint8_t>(e.lost_mask | (1U << dest));
  }
  ++s.count;
  ++queued_;
  ++counters_.sent;
  counters_.bytes_sent += static_cast<std::uint64_t>(bytes);
  return true;
}

int RadioChannel::next_due(double t_now) const {
  int best = -1;
  if (queued_ == 0) return best;
  for (int node = 0; node < kNodes; ++node) {
    const Sender& s = senders_[static_cast<std::size_t>(node)];
    if (s.count == 0) continue;
    const Entry& e = slot(node, s.head);
    if (e.arrival > t_now) continue;
    if (best < 0) {
      best = node;
      continue;
    }
    const Entry& b = slot(best, senders_[static_cast<std::size_t>(best)].head);
    if (e.arrival < b.arrival || (e.arrival == b.arrival && e.seq < b.seq)) best = node;
  }
  return best;
}

void RadioChannel::retire_front(int node) {
  Sender& s = senders_[static_cast<std::size_t>(node)];
  s.head = (s.head + 1) % cfg_.queue_capacity;
  --s.count;
  --queued_;
}

double RadioChannel::next_arrival() const {
  double t = std::numeric_limits<double>::infinity();
  if (queued_ == 0) return t;
  for (int node = 0; node < kNodes; ++node) {
    const Sender& s = senders_[static_cast<std::size_t>(node)];
    if (s.count > 0) t = std::fmin(t, slot(node, s.head).arrival);
  }
  return t;
}

}  // namespace spheres::plant
