// Simulated RF channels STS/STL (Section 2.1.1) with the init_comm token ring (Section 4.3.10).
// Every expectation is derived from the model's definition (slot arithmetic, air time =
// bytes / bandwidth, the wait distribution of a uniformly random phase in the ring), never copied
// from a run of the code.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "spheres/config/yaml_node.hpp"
#include "spheres/plant/radio.hpp"

using spheres::config::ConfigError;
using spheres::config::Node;
using spheres::hal::Channel;
using spheres::hal::RadioPacket;
using spheres::plant::parse_radio_channel;
using spheres::plant::RadioChannel;
using spheres::plant::RadioChannelConfig;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint8_t kSpheres = 0x0E;  // init_comm(TRUE, TRUE, TRUE): spheres 1..3, no ground

// `tag` rides in sent_us so a test can find its packet again.
RadioPacket packet(int from, std::uint8_t to_mask, int length, std::int64_t tag,
                   Channel ch = Channel::STS) {
  RadioPacket p;
  p.channel = ch;
  p.from = static_cast<std::uint8_t>(from);
  p.to_mask = to_mask;
  p.length = static_cast<std::uint16_t>(length);
  p.sent_us = tag;
  return p;
}

struct Delivery {
  int dest = 0;
  int from = 0;
  std::int64_t tag = 0;
  double t = 0.0;
  bool operator==(const Delivery& o) const {
    return dest == o.dest && from == o.from && tag == o.tag && t == o.t;
  }
};

void drain(RadioChannel& ch, double t_now, std::vector<Delivery>& out) {
  ch.deliver_until(t_now, [&](int dest, const RadioPacket& p, double t) {
    out.push_back({dest, p.from, p.sent_us, t});
  });
}

// Test-side uniform [0, 1) draws, independent of the channel's generator.
struct Uniform {
  explicit Uniform(std::uint64_t seed) : rng(seed) {}
  double operator()() { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
  std::mt19937_64 rng;
};

int popcount(unsigned m) {
  int n = 0;
  for (; m != 0U; m >>= 1) n += static_cast<int>(m & 1U);
  return n;
}

// Dyadic numbers, so the analytic times below are exact in binary floating point.
RadioChannelConfig dyadic_config() {
  RadioChannelConfig c;
  c.latency = 0x1.0p-7;   // 0.0078125 s
  c.bandwidth = 1024.0;   // bytes/s
  c.loss = 0.0;
  c.token_slot = 0.125;   // s; a ring of 3 spheres has a 0.375 s round
  c.header_bytes = 8;
  c.queue_capacity = 256;
  return c;
}

}  // namespace

TEST_CASE("radio: a single packet on an idle channel arrives at slot start + air time + latency",
          "[plant][radio]") {
  const RadioChannelConfig c = dyadic_config();
  const double air = (56 + 8) / 1024.0;  // 0.0625 s
  // Ring of spheres 1, 2, 3: sphere 2 (position 1) holds the token in [0.125, 0.25) + k * 0.375.
  struct Case {
    const char* what;
    double t_send;
    double t_start;
  };
  const Case cases[] = {
      {"before its first slot", 0.0, 0.125},
      {"inside its slot, fits", 0.15625, 0.15625},
      {"fits exactly to the slot end", 0.1875, 0.1875},
      {"inside its slot, does not fit: next round", 0.1953125, 0.125 + 0.375},
      {"during another sphere's slot", 0.3, 0.125 + 0.375},
      {"several rounds later", 10 * 0.375 + 0.25, 11 * 0.375 + 0.125},
  };
  for (const Case& k : cases) {
    INFO(k.what);
    RadioChannel ch(Channel::STS, c, 1);
    ch.set_participants(kSpheres);
    REQUIRE(ch.send(packet(2, 0x0F, 56, 7), k.t_send));
    const double arrival = k.t_start + air + c.latency;
    REQUIRE(ch.next_arrival() == arrival);
    std::vector<Delivery> got;
    drain(ch, std::nextafter(arrival, 0.0), got);
    REQUIRE(got.empty());
    drain(ch, arrival, got);
    // to_mask 0x0F names ground (not in the ring) and the sender itself: only 1 and 3 receive.
    REQUIRE(got == std::vector<Delivery>{{1, 2, 7, arrival}, {3, 2, 7, arrival}});
    REQUIRE(ch.pending(2) == 0);
    REQUIRE(ch.next_arrival() == kInf);
  }

  SECTION("flight-like numbers; a packet longer than a slot starts at a slot start") {
    RadioChannelConfig d;  // defaults: 7200 B/s, 5 ms slots, 2 ms latency, 8-byte header
    d.loss = 0.0;
    RadioChannel ch(Channel::STL, d, 1);
    ch.set_participants(0x03);  // ground (position 0) and sphere 1 (position 1): 10 ms round
    // Sphere 1 holds [5, 10) ms + k * 10 ms. 32 + 8 bytes take 5.56 ms > 5 ms: such a packet
    // may only start at a slot start. Sent at 12.3 ms (ground's slot) it starts at 15 ms.
    REQUIRE(ch.send(packet(1, 0x01, 32, 1, Channel::STL), 0.0123));
    std::vector<Delivery> got;
    drain(ch, kInf, got);
    REQUIRE(got.size() == 1);
    REQUIRE(got[0].dest == 0);
    const double air40 = 40.0 / 7200.0;
    REQUIRE(got[0].t == Approx(0.015 + air40 + 0.002).margin(1e-12));
    // Sent at 35.5 ms, inside sphere 1's slot [35, 40) ms: it waits for the start at 45 ms.
    REQUIRE(ch.send(packet(1, 0x01, 32, 2, Channel::STL), 0.0355));
    drain(ch, kInf, got);
    REQUIRE(got.size() == 2);
    REQUIRE(got[1].t == Approx(0.045 + air40 + 0.002).margin(1e-12));
  }
}

TEST_CASE("radio: latency statistics of 10 000 random sends match the token-ring wait", "[plant][radio]") {
  // Three spheres in the ring, slot s, round R = 3 * s, air time a < s. A packet sent at a
  // uniformly random phase phi of its sender's slot cycle (phi = 0 at its slot start) on an idle
  // sender goes at once if phi <= s - a, else waits R - phi for the next slot. So the wait W is
  //   P(W = 0) = (s - a) / R,  E[W] = (R - s + a)^2 / (2R),  E[W^2] = (R - s + a)^3 / (3R),
  //   sup W = R - s + a,
  // and latency = W + a + cfg.latency. Senders never contend (only the token holder sends).
  RadioChannelConfig c;
  c.latency = 0.002;
  c.bandwidth = 7200.0;
  c.loss = 0.1;
  c.token_slot = 0.005;
  c.header_bytes = 8;
  c.queue_capacity = 4;
  const int length = 10;
  const double s = c.token_slot, R = 3 * s, a = (length + c.header_bytes) / c.bandwidth;  // a = 2.5 ms
  const double w_max = R - s + a;
  const double mean_w = w_max * w_max / (2 * R);
  const double var_w = w_max * w_max * w_max / (3 * R) - mean_w * mean_w;

  RadioChannel ch(Channel::STS, c, 2024);
  ch.set_participants(kSpheres);
  // Send k goes from sphere 1 + k % 3 at k * D + U * R: uniform phase, and D > 2R + a leaves each
  // sender idle again before its next send (the analysis above assumes an idle sender).
  const int n = 10000;
  const double D = 0.05;
  Uniform u(99);
  std::vector<double> t_send(n);
  std::vector<Delivery> got;
  for (int k = 0; k < n; ++k) {
    t_send[k] = k * D + u() * R;
    drain(ch, t_send[k], got);
    const int from = 1 + k % 3;
    REQUIRE(ch.send(packet(from, 0x0E, length, k), t_send[k]));
  }
  drain(ch, kInf, got);

  // Loss: 2 copies per packet (the two other spheres), independent, p = 0.1.
  const double copies = 2.0 * n;
  REQUIRE(ch.counters().delivered + ch.counters().lost == 2U * n);
  REQUIRE(got.size() == ch.counters().delivered);
  const double loss_fraction = static_cast<double>(ch.counters().lost) / copies;
  const double loss_sigma = std::sqrt(c.loss * (1 - c.loss) / copies);
  INFO("loss fraction " << loss_fraction << ", expected " << c.loss << " +- " << loss_sigma);
  CHECK(std::fabs(loss_fraction - c.loss) < 4 * loss_sigma);

  // Latency per packet (both copies of a packet arrive together; count each packet once).
  std::vector<double> latency(n, -1.0);
  for (const Delivery& d : got) latency[static_cast<std::size_t>(d.tag)] = d.t - t_send[static_cast<std::size_t>(d.tag)];
  double sum = 0, lo = kInf, hi = 0;
  int m = 0;
  for (double l : latency) {
    if (l < 0) continue;  // both copies lost
    sum += l;
    lo = std::min(lo, l);
    hi = std::max(hi, l);
    ++m;
  }
  const double mean = sum / m;
  const double expected_mean = mean_w + a + c.latency;
  const double expected_max = w_max + a + c.latency;
  const double mean_sigma = std::sqrt(var_w / m);
  INFO("latency mean " << mean << " (expected " << expected_mean << " +- " << mean_sigma << "), min " << lo
                       << " (expected " << a + c.latency << "), max " << hi << " (sup " << expected_max << ")");
  CHECK(std::fabs(mean - expected_mean) < 4 * mean_sigma);
  CHECK(lo == Approx(a + c.latency).margin(1e-9));  // P(W = 0) = 1/6: reached many times
  CHECK(hi <= expected_max + 1e-9);
  // P(W > w_max - x) = x / R, so all m waits miss the top 10 R / m with probability e^-10.
  CHECK(hi >= expected_max - 10 * R / m);
}

TEST_CASE("radio: single-participant ring with slot >> air time", "[plant][radio]") {
  // One participant: round = slot. With a = 1/64 s and s = 1 s a send waits only when it falls
  // in the last a of the slot; sending at phases in [0, s - a] gives latency a + latency exactly.
  RadioChannelConfig c = dyadic_config();
  c.token_slot = 1.0;
  RadioChannel ch(Channel::STL, c, 5);
  ch.set_participants(0x01 | 0x02);  // ground and sphere 1; sphere 1 holds [1, 2) + 2k
  RadioChannel solo(Channel::STL, c, 5);
  solo.set_participants(0x01);  // ground alone: holds the token all the time
  const double a = (8 + 8) / 1024.0;
  Uniform u(3);
  std::vector<Delivery> got;
  for (int k = 0; k < 1000; ++k) {
    const double t = 2.0 * k + 1.0 + u() * (1.0 - a);  // inside sphere 1's slot, fits
    REQUIRE(ch.send(packet(1, 0x01, 8, k, Channel::STL), t));
    drain(ch, kInf, got);
    REQUIRE(got.back().t == Approx(t + a + c.latency).margin(1e-12));
    // Ground alone sends to nobody in the ring (sphere 1 is not a participant): nothing arrives,
    // but the packet is on the air, and in the queue, until its would-be arrival.
    REQUIRE(solo.send(packet(0, 0x02, 8, k, Channel::STL), t));
    REQUIRE(solo.next_arrival() == Approx(t + a + c.latency).margin(1e-12));
    drain(solo, kInf, got);
    REQUIRE(solo.pending(0) == 0);
  }
  REQUIRE(got.size() == 1000);
  REQUIRE(solo.counters().sent == 1000);
  REQUIRE(solo.counters().delivered + solo.counters().lost == 0);
}

TEST_CASE("radio: a burst drains at the configured bandwidth", "[plant][radio]") {
  SECTION("token held all the time: N packets take exactly N air times") {
    // 36 bytes at 7200 B/s = 5 ms; four fill a 20 ms slot exactly (not representable in binary:
    // packets that end on the slot boundary must still go in this slot).
    RadioChannelConfig c;
    c.bandwidth = 7200.0;
    c.token_slot = 0.02;
    c.latency = 0.003;
    c.header_bytes = 8;
    c.queue_capacity = 256;
    RadioChannel ch(Channel::STS, c, 1);
    ch.set_participants(0x02);
    const int n = 200;
    for (int k = 0; k < n; ++k) REQUIRE(ch.send(packet(1, 0x0F, 28, k), 0.0));
    // Sphere 1 alone: no destination, but the packets still go on the air; nothing arrives.
    std::vector<Delivery> got;
    drain(ch, kInf, got);
    REQUIRE(got.empty());
    REQUIRE(ch.counters().bytes_sent == 36U * n);

    RadioChannel pair(Channel::STS, c, 1);
    pair.set_participants(0x06);  // spheres 1, 2: sphere 1 holds [0, 20) ms + k * 40 ms
    for (int k = 0; k < n; ++k) REQUIRE(pair.send(packet(1, 0x04, 28, k), 0.0));
    drain(pair, kInf, got);
    REQUIRE(got.size() == n);
    // Packet k: slot k / 4 of sphere 1, place k % 4 in it.
    const double a = 36.0 / 7200.0;
    for (int k = 0; k < n; ++k) {
      INFO("packet " << k);
      REQUIRE(got[k].tag == k);
      REQUIRE(got[k].t == Approx((k / 4) * 0.04 + (k % 4 + 1) * a + c.latency).margin(1e-9));
    }
    // While holding the token the channel moves exactly `bandwidth` bytes per second.
    const double t_end = got.back().t - c.latency;
    const double on_air = t_end - (n / 4 - 1) * 0.02;  // minus the slots of sphere 2
    REQUIRE(36.0 * n / on_air == Approx(c.bandwidth).epsilon(1e-9));
  }

  SECTION("three spheres, packets not dividing the slot") {
    // a = 20 / 1024 s, slot 0.125 s: m = floor(s / a) = 6 packets per slot, round R = 0.375 s.
    // Sent at t = 0 by sphere 1 (position 0): packet k ends at (k / m) R + (k % m + 1) a, so the
    // burst of N ends at T = floor((N-1)/m) R + ((N-1) % m + 1) a.
    const RadioChannelConfig c = dyadic_config();
    RadioChannel ch(Channel::STS, c, 1);
    ch.set_participants(kSpheres);
    const int n = 100, m = 6;
    const double a = 20 / 1024.0, R = 0.375;
    for (int k = 0; k < n; ++k) REQUIRE(ch.send(packet(1, 0x04, 12, k), 0.0));
    std::vector<Delivery> got;
    drain(ch, kInf, got);
    REQUIRE(got.size() == n);
    for (int k = 0; k < n; ++k) REQUIRE(got[k].t == (k / m) * R + (k % m + 1) * a + c.latency);
    const double T = ((n - 1) / m) * R + ((n - 1) % m + 1) * a;
    REQUIRE(got.back().t - c.latency == T);
    REQUIRE(ch.counters().bytes_sent == 20U * n);
  }
}

TEST_CASE("radio: delivery is in arrival-time order per destination and FIFO per sender", "[plant][radio]") {
  // Ground and all spheres sending bursts at random times with random lengths and masks, and
  // deliver_until called at random step times: every copy comes out in the first call whose
  // t_now reaches its arrival, in non-decreasing arrival order, and each sender's packets reach
  // each destination in the order they were sent.
  RadioChannelConfig c;
  c.loss = 0.2;
  c.queue_capacity = 16;
  RadioChannel ch(Channel::STL, c, 7);
  ch.set_participants(0x0F);
  Uniform u(11);
  std::vector<Delivery> got;
  double t = 0.0, t_prev_call = -kInf;
  std::int64_t tag = 0;
  for (int step = 0; step < 3000; ++step) {
    t += u() * 0.004;
    const std::size_t before = got.size();
    drain(ch, t, got);
    for (std::size_t i = before; i < got.size(); ++i) {
      REQUIRE(got[i].t <= t);
      REQUIRE(got[i].t > t_prev_call);
      if (i > 0) REQUIRE(got[i].t >= got[i - 1].t);
    }
    t_prev_call = t;
    const int from = static_cast<int>(u() * 4);
    const int burst = 1 + static_cast<int>(u() * 3);
    for (int b = 0; b < burst; ++b) {
      const auto mask = static_cast<std::uint8_t>(u() * 16);
      ch.send(packet(from, mask, static_cast<int>(u() * 65), tag, Channel::STL), t);
      ++tag;
    }
  }
  drain(ch, kInf, got);
  REQUIRE(ch.counters().rejected_queue_full > 0);  // the bursts did contend for the queues
  for (int dest = 0; dest < RadioChannel::kNodes; ++dest) {
    double last_t = -kInf;
    std::int64_t last_tag[RadioChannel::kNodes] = {-1, -1, -1, -1};
    for (const Delivery& d : got) {
      if (d.dest != dest) continue;
      REQUIRE(d.from != dest);
      REQUIRE(d.t >= last_t);
      REQUIRE(d.tag > last_tag[d.from]);
      last_t = d.t;
      last_tag[d.from] = d.tag;
    }
  }
}

TEST_CASE("radio: equal arrival times come out in send order, then by destination", "[plant][radio]") {
  // With no header and empty payloads the air time is 0, so packets from one sender sent together
  // all arrive at the same instant. Uses the two-argument form of the callback.
  RadioChannelConfig c = dyadic_config();
  c.header_bytes = 0;
  RadioChannel ch(Channel::STS, c, 1);
  ch.set_participants(kSpheres);
  for (int k = 0; k < 3; ++k) REQUIRE(ch.send(packet(1, 0x0C, 0, k), 0.0));
  std::vector<std::pair<int, std::int64_t>> got;
  ch.deliver_until(c.latency, [&](int dest, const RadioPacket& p) { got.emplace_back(dest, p.sent_us); });
  REQUIRE(got == std::vector<std::pair<int, std::int64_t>>{{2, 0}, {3, 0}, {2, 1}, {3, 1}, {2, 2}, {3, 2}});

  // Two senders tie: at 512 B/s with a 32-byte header, sphere 1's 64-byte packet (0.1875 s, longer
  // than the 0.125 s slot) starts at 0 and sphere 2's empty one (0.0625 s) at its slot start
  // 0.125: both end at 0.1875. The one sent first comes out first, whichever sender it is.
  c.bandwidth = 512.0;
  c.header_bytes = 32;
  for (int first = 1; first <= 2; ++first) {
    RadioChannel tie(Channel::STS, c, 1);
    tie.set_participants(kSpheres);
    const int second = 3 - first;
    REQUIRE(tie.send(packet(first, 0x08, first == 1 ? 64 : 0, first), 0.0));
    REQUIRE(tie.send(packet(second, 0x08, second == 1 ? 64 : 0, second), 0.0));
    std::vector<Delivery> out;
    drain(tie, kInf, out);
    const double t = 0.1875 + c.latency;
    REQUIRE(out == std::vector<Delivery>{{3, first, first, t}, {3, second, second, t}});
  }
}

TEST_CASE("radio: a destination may reply from inside deliver_until", "[plant][radio]") {
  // Spheres 1 and 2, round 0.25 s: sphere 1 holds [0, 0.125), sphere 2 [0.125, 0.25). The
  // request (a = 0.0625 s) arrives at 0.0703125; sphere 2's reply, sent then, waits for its slot
  // at 0.125 and arrives at 0.125 + 0.0625 + 0.0078125 = 0.1953125, within the same call.
  const RadioChannelConfig c = dyadic_config();
  RadioChannel ch(Channel::STS, c, 1);
  ch.set_participants(0x06);
  REQUIRE(ch.send(packet(1, 0x04, 56, 0), 0.0));
  std::vector<Delivery> got;
  ch.deliver_until(1.0, [&](int dest, const RadioPacket& p, double t) {
    got.push_back({dest, p.from, p.sent_us, t});
    if (dest == 2) REQUIRE(ch.send(packet(2, 0x02, 56, 1), t));
  });
  REQUIRE(got == std::vector<Delivery>{{2, 1, 0, 0.0703125}, {1, 2, 1, 0.1953125}});
  REQUIRE(ch.next_arrival() == kInf);
}

TEST_CASE("radio: refusals and destinations", "[plant][radio]") {
  RadioChannelConfig c = dyadic_config();
  c.queue_capacity = 3;
  RadioChannel ch(Channel::STS, c, 1);
  std::vector<Delivery> got;

  SECTION("nobody takes part before init_comm") {
    REQUIRE_FALSE(ch.send(packet(1, 0x04, 4, 0), 0.0));
    REQUIRE(ch.counters().rejected_not_participant == 1);
    REQUIRE(ch.counters().sent == 0);
  }
  SECTION("non-participant sender is refused; non-participant destination and the sender get nothing") {
    ch.set_participants(0x06);  // spheres 1 and 2
    REQUIRE_FALSE(ch.send(packet(3, 0x06, 4, 0), 0.0));
    REQUIRE(ch.counters().rejected_not_participant == 1);
    REQUIRE(ch.send(packet(1, 0x0F, 4, 1), 0.0));  // ground, 1 (itself), 2, 3
    drain(ch, kInf, got);
    REQUIRE(got.size() == 1);
    REQUIRE(got[0].dest == 2);
    REQUIRE(ch.counters().sent == 1);
    REQUIRE(ch.counters().delivered == 1);
  }
  SECTION("queue full until the packets have been delivered") {
    ch.set_participants(0x06);
    for (int k = 0; k < 3; ++k) REQUIRE(ch.send(packet(1, 0x04, 4, k), 0.0));
    REQUIRE(ch.pending(1) == 3);
    REQUIRE_FALSE(ch.send(packet(1, 0x04, 4, 3), 0.0));
    REQUIRE(ch.counters().rejected_queue_full == 1);
    REQUIRE(ch.send(packet(2, 0x02, 4, 4), 0.0));  // queues are per sender
    drain(ch, kInf, got);
    REQUIRE(ch.pending(1) == 0);
    REQUIRE(ch.send(packet(1, 0x04, 4, 5), 1.0));
    REQUIRE(ch.counters().sent == 5);
  }
  SECTION("malformed packets") {
    ch.set_participants(0x0F);
    REQUIRE(ch.send(packet(1, 0x04, RadioPacket::kMaxPayload, 0), 0.0));
    REQUIRE_FALSE(ch.send(packet(1, 0x04, RadioPacket::kMaxPayload + 1, 1), 0.0));
    REQUIRE_FALSE(ch.send(packet(4, 0x04, 4, 2), 0.0));                 // no node 4
    REQUIRE_FALSE(ch.send(packet(1, 0x14, 4, 3), 0.0));                 // mask bit 4
    REQUIRE_FALSE(ch.send(packet(1, 0x04, 4, 4, Channel::STL), 0.0));   // wrong channel
    REQUIRE(ch.counters().rejected_malformed == 4);
    REQUIRE(ch.counters().rejected_queue_full == 0);
    REQUIRE(ch.counters().sent == 1);
  }
  SECTION("bad configurations built in code are refused") {
    RadioChannelConfig bad = c;
    bad.bandwidth = 0.0;
    REQUIRE_THROWS_AS(RadioChannel(Channel::STS, bad, 1), std::invalid_argument);
    bad = c;
    bad.queue_capacity = 0;
    REQUIRE_THROWS_AS(RadioChannel(Channel::STS, bad, 1), std::invalid_argument);
  }
}

TEST_CASE("radio: counters are consistent", "[plant][radio]") {
  RadioChannelConfig c;
  c.loss = 0.5;
  c.queue_capacity = 8;
  RadioChannel ch(Channel::STL, c, 42);
  ch.set_participants(0x0B);  // ground, spheres 1 and 3
  Uniform u(5);
  std::uint64_t copies = 0, bytes = 0, accepted = 0, refused = 0;
  std::vector<Delivery> got;
  for (int k = 0; k < 2000; ++k) {
    const double t = k * 0.003;
    drain(ch, t, got);
    // Here the packets with arrival <= t are retired, the rest are in flight.
    REQUIRE(ch.counters().delivered + ch.counters().lost <= copies);
    const int from = static_cast<int>(u() * 4);
    const auto mask = static_cast<std::uint8_t>(u() * 16);
    const int length = static_cast<int>(u() * 65);
    if (ch.send(packet(from, mask, length, k, Channel::STL), t)) {
      ++accepted;
      copies += static_cast<std::uint64_t>(popcount(mask & 0x0BU & ~(1U << from)));
      bytes += static_cast<std::uint64_t>(length + c.header_bytes);
    } else {
      ++refused;
    }
  }
  drain(ch, kInf, got);
  const auto& n = ch.counters();
  REQUIRE(n.sent == accepted);
  REQUIRE(n.rejected_not_participant + n.rejected_queue_full + n.rejected_malformed == refused);
  REQUIRE(n.rejected_not_participant > 0);  // sphere 2 is not in the ring
  REQUIRE(n.delivered + n.lost == copies);
  REQUIRE(n.delivered == got.size());
  REQUIRE(n.bytes_sent == bytes);
}

TEST_CASE("radio: same seed gives the same run, another seed another loss pattern", "[plant][radio]") {
  RadioChannelConfig c;
  c.loss = 0.5;
  auto run = [&](std::uint64_t seed) {
    RadioChannel ch(Channel::STS, c, seed);
    ch.set_participants(kSpheres);
    std::vector<Delivery> got;
    for (int k = 0; k < 300; ++k) {
      const double t = k * 0.01;
      drain(ch, t, got);
      REQUIRE(ch.send(packet(1 + k % 3, 0x0E, k % 40, k), t));
    }
    drain(ch, kInf, got);
    return got;
  };
  const auto a = run(1), b = run(1), other = run(2);
  REQUIRE(a.size() > 0);
  REQUIRE(a == b);
  // 600 copies lost with probability 1/2 each: the two patterns coincide with probability 2^-600.
  REQUIRE_FALSE(a == other);
  // Only which copies are lost differs, not when the survivors arrive.
  for (const Delivery& d : other) {
    for (const Delivery& e : a)
      if (e.tag == d.tag) REQUIRE(e.t == d.t);
  }
}

TEST_CASE("radio: parse_radio_channel", "[plant][radio]") {
  const std::string good =
      "sts:\n"
      "  latency: 0.002\n"
      "  bandwidth: 7200\n"
      "  loss: 0.05\n"
      "  token_slot: 0.005\n"
      "  header_bytes: 8\n"
      "  queue_capacity: 64\n";
  auto parse = [](const std::string& text) {
    return parse_radio_channel(Node::load_string(text, "radio.yaml").at("sts"));
  };
  auto error = [&](const std::string& text) -> ConfigError {
    try {
      parse(text);
    } catch (const ConfigError& e) {
      return e;
    }
    FAIL("expected a ConfigError");
    throw std::logic_error("unreachable");
  };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    return t;
  };

  const RadioChannelConfig c = parse(good);
  REQUIRE(c.latency == 0.002);
  REQUIRE(c.bandwidth == 7200.0);
  REQUIRE(c.loss == 0.05);
  REQUIRE(c.token_slot == 0.005);
  REQUIRE(c.header_bytes == 8);
  REQUIRE(c.queue_capacity == 64);

  SECTION("missing key: reported at the map (the project's convention), naming the key") {
    const ConfigError e = error(replace("  token_slot: 0.005\n", ""));
    REQUIRE(e.key_path() == "sts");
    REQUIRE(e.where().file == "radio.yaml");
    REQUIRE(e.where().line == 2);
    REQUIRE_THAT(e.message(), Catch::Contains("missing required key 'token_slot'"));
  }
  SECTION("negative latency") {
    const ConfigError e = error(replace("latency: 0.002", "latency: -0.001"));
    REQUIRE(e.key_path() == "sts.latency");
    REQUIRE(e.where().line == 2);
    REQUIRE_THAT(e.message(), Catch::Contains("out of range"));
  }
  SECTION("loss above 1") {
    const ConfigError e = error(replace("loss: 0.05", "loss: 1.5"));
    REQUIRE(e.key_path() == "sts.loss");
    REQUIRE(e.where().line == 4);
    REQUIRE_THAT(e.message(), Catch::Contains("out of range"));
  }
  SECTION("unknown key, integer expected, zero bandwidth") {
    REQUIRE(error(replace("loss:", "los:")).key_path() == "sts.los");
    REQUIRE(error(replace("header_bytes: 8", "header_bytes: 8.5")).key_path() == "sts.header_bytes");
    REQUIRE(error(replace("bandwidth: 7200", "bandwidth: 0")).key_path() == "sts.bandwidth");
    REQUIRE(error(replace("queue_capacity: 64", "queue_capacity: 0")).key_path() == "sts.queue_capacity");
  }
}
