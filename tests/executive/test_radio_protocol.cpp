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
                         MsgType::State, MsgType::NextIrTime, MsgType::TestDone};
  for (MsgType t : all) {
    Message m;
    m.type = t;
    m.stamp_ms = 123456;
    m.time_ms = -1;
    m.maneuver = 7;
    m.state = s;
    hal::RadioPacket p;
    encode(m, p);
    REQUIRE(p.length <= hal::RadioPacket::kMaxPayload);
    const auto d = decode(p);
    REQUIRE(d.has_value());
    REQUIRE(d->type == t);
    REQUIRE(d->stamp_ms == 123456);
    if (t == MsgType::Ready || t == MsgType::ForceNext) REQUIRE(d->maneuver == 7);
    if (t == MsgType::TerminateCommand || t == MsgType::ForceTerminate) {
      REQUIRE(d->maneuver == 7);
      REQUIRE(d->time_ms == -1);
    }
    if (t == MsgType::State) {
      REQUIRE((d->state.position - s.position).norm() < 1e-6);  // float on the wire
      REQUIRE((d->state.attitude.v - s.attitude.v).norm() < 1e-6);
    }
  }
}

TEST_CASE("every ground command round-trips, with its test number for begin test only", "[executive][radio]") {
  using G = sci::GroundCommandType;
  for (G c : {G::PowerOn, G::Enable, G::BeginTest, G::Abort, G::PowerOff}) {
    hal::RadioPacket p;
    encode(ground_message(c, 3, 4200), p);
    REQUIRE(p.length == 7);  // header 5 + command + test
    REQUIRE(p.payload[0] == 32);
    REQUIRE(p.payload[5] == static_cast<std::uint8_t>(c));
    const auto d = decode(p);
    REQUIRE(d.has_value());
    REQUIRE(d->type == MsgType::Ground);
    REQUIRE(d->command == c);
    REQUIRE(d->stamp_ms == 4200);
    REQUIRE(d->test == (c == G::BeginTest ? 3 : 0));
  }
  hal::RadioPacket p;
  encode(ground_message(G::Abort, 0, 0), p);
  p.payload[5] = 5;  // past the last command
  REQUIRE_FALSE(decode(p).has_value());
  p.payload[5] = static_cast<std::uint8_t>(G::Abort);
  p.payload[6] = 2;  // a test number on a command that takes none
  REQUIRE_FALSE(decode(p).has_value());
}

TEST_CASE("SCI messages keep their meaning over the radio", "[executive][radio]") {
  const sci::SciMessage::Type types[] = {sci::SciMessage::Ready, sci::SciMessage::TerminateCommand,
                                         sci::SciMessage::ForceTerminate, sci::SciMessage::ForceNext,
                                         sci::SciMessage::StateShare};
  const MsgType wire[] = {MsgType::Ready, MsgType::TerminateCommand, MsgType::ForceTerminate, MsgType::ForceNext,
                          MsgType::State};
  for (std::size_t i = 0; i < 5; ++i) {
    sci::SciMessage s;
    s.type = types[i];
    s.maneuver = 4;
    s.test_time = 12.5;
    s.delay = 0.75;  // the action time goes out as one absolute test time (B.3.4)
    s.state.position = Vec3(0.25, -0.5, 1.0);
    const Message m = from_sci(s, 9000);
    REQUIRE(m.type == wire[i]);
    REQUIRE(is_sci(m.type));
    REQUIRE(m.time_ms == 13250);
    hal::RadioPacket p;
    encode(m, p);
    const auto d = decode(p);
    REQUIRE(d.has_value());
    const sci::SciMessage r = to_sci(*d);
    REQUIRE(r.type == types[i]);
    REQUIRE(r.sent_at == 9.0);
    // Ready carries the sender's maneuver: a Ready heard before this sphere reaches that maneuver
    // must still count when it does (begin_maneuver, 4.3.6).
    if (types[i] != sci::SciMessage::StateShare) REQUIRE(r.maneuver == 4);
    if (types[i] == sci::SciMessage::TerminateCommand || types[i] == sci::SciMessage::ForceTerminate) {
      REQUIRE(r.test_time == 13.25);
      REQUIRE(r.delay == 0.0);
    }
    if (types[i] == sci::SciMessage::StateShare) REQUIRE(r.state.position.x() == 0.25);
  }
  REQUIRE_FALSE(is_sci(MsgType::NextIrTime));
  REQUIRE_FALSE(is_sci(MsgType::TestDone));
  REQUIRE_FALSE(is_sci(MsgType::Ground));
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
  hal::RadioPacket bp;
  encode(ground_message(sci::GroundCommandType::BeginTest, 0, 0), bp);  // tests are numbered 1..200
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
