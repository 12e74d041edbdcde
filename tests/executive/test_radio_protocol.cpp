// Radio protocol: every message round-trips; malformed or truncated packets are rejected.
#include <catch2/catch.hpp>

#include "../support/random.hpp"
#include "spheres/executive/radio_protocol.hpp"

using namespace spheres;
using namespace spheres::exec;

TEST_CASE("every message type round-trips through a packet", "[executive][radio]") {
  State s;
  s.position = Vec3(1.25, 0.5, -0.75);
  s.velocity = Vec3(0.01, -0.02, 0.03);
  s.attitude = normalized(Quaternion(0.1, 0.2, 0.3, 0.9));
  s.rate = Vec3(0.1, 0.0, -0.05);
  const MsgType all[] = {MsgType::Ready, MsgType::TerminateCommand, MsgType::ForceTerminate, MsgType::ForceNext,
                         MsgType::State, MsgType::NextIrTime, MsgType::TestDone, MsgType::PowerOn, MsgType::Enable,
                         MsgType::BeginTest, MsgType::Abort, MsgType::PowerOff};
  for (MsgType t : all) {
    Message m;
    m.type = t;
    m.stamp_ms = 123456;
    m.time_ms = -1;
    m.maneuver = 7;
    m.test = 3;
    m.state = s;
    hal::RadioPacket p;
    encode(m, p);
    REQUIRE(p.length <= hal::RadioPacket::kMaxPayload);
    const auto d = decode(p);
    REQUIRE(d.has_value());
    REQUIRE(d->type == t);
    REQUIRE(d->stamp_ms == 123456);
    if (t == MsgType::TerminateCommand || t == MsgType::ForceTerminate) {
      REQUIRE(d->maneuver == 7);
      REQUIRE(d->time_ms == -1);
    }
    if (t == MsgType::BeginTest) REQUIRE(d->test == 3);
    if (t == MsgType::State) {
      REQUIRE((d->state.position - s.position).norm() < 1e-6);  // float on the wire
      REQUIRE((d->state.attitude.v - s.attitude.v).norm() < 1e-6);
    }
  }
}

TEST_CASE("malformed and truncated packets are rejected, random bytes never crash", "[executive][radio]") {
  Message m;
  m.type = MsgType::State;
  hal::RadioPacket good;
  encode(m, good);
  hal::RadioPacket p = good;
  p.length = static_cast<std::uint16_t>(good.length - 1);  // truncated
  REQUIRE_FALSE(decode(p).has_value());
  p = good;
  p.payload[0] = 99;  // unknown type
  REQUIRE_FALSE(decode(p).has_value());
  p = good;
  p.length = 0;
  REQUIRE_FALSE(decode(p).has_value());
  p = good;
  p.length = 200;  // longer than the payload
  REQUIRE_FALSE(decode(p).has_value());
  p = good;
  p.payload[5] = p.payload[6] = 0xFF;  // a NaN float in the state
  p.payload[7] = 0xFF;
  p.payload[8] = 0x7F;
  REQUIRE_FALSE(decode(p).has_value());
  Message b;
  b.type = MsgType::BeginTest;
  b.test = 0;  // tests are numbered 1..200
  hal::RadioPacket bp;
  encode(b, bp);
  REQUIRE_FALSE(decode(bp).has_value());

  test::Random rnd(9);
  int accepted = 0;
  for (int i = 0; i < 100000; ++i) {
    hal::RadioPacket r;
    r.length = static_cast<std::uint16_t>(rnd.uniform(0, 70));
    for (auto& byte : r.payload) byte = static_cast<std::uint8_t>(rnd.uniform(0, 256));
    accepted += decode(r).has_value();
  }
  REQUIRE(accepted < 2000);  // only the rare byte pattern with a valid type and exact length
}
