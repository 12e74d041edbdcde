// The HIL wire types (src/plant/hil/spheres_hil.idl) and their conversions to and from the HAL
// types: exact round trips HAL -> wire -> HAL, also through the CDR bytes that go on the wire;
// rejection of what no hardware could send; topic names and the QoS table.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "spheres/hil/spheres_hilPubSubTypes.h"
#include "spheres/hil/wires.hpp"

using namespace spheres;
using namespace spheres::hil;

namespace {

// Bit-for-bit equality of arrays (distinguishes -0.0 from 0.0; the conversions copy bits).
template <class A>
bool same_bits(const A& a, const A& b) {
  return std::memcmp(a.data(), b.data(), sizeof(A)) == 0;
}

// Serializes a wire sample with its generated TopicDataType and reads it back: what a reader gets.
template <class PubSub, class W>
W through_cdr(const W& in) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  REQUIRE(type.serialize(const_cast<W*>(&in), &payload));
  W out;
  REQUIRE(type.deserialize(&payload, &out));
  return out;
}

struct Values {
  std::mt19937_64 rng{20261210};
  // Awkward doubles as well as ordinary ones: signed zero, subnormal, extremes.
  double next() {
    static const double special[] = {-0.0, 0.0, std::numeric_limits<double>::denorm_min(),
                                     std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
                                     std::numeric_limits<double>::min(), 1e-300, -123456.789};
    const auto k = rng() % 16;
    if (k < 8) return special[k];
    return std::uniform_real_distribution<double>(-1e3, 1e3)(rng);
  }
  std::int64_t i64() { return static_cast<std::int64_t>(rng()); }
  std::uint8_t u8() { return static_cast<std::uint8_t>(rng()); }
};

const Stamp kStamp{2, 4000000001U, -9000000000000000001LL};

}  // namespace

TEST_CASE("IMU samples round-trip exactly HAL -> wire -> HAL, also through CDR", "[hil][convert]") {
  Values v;
  for (int i = 0; i < 200; ++i) {
    hal::ImuSample in;
    in.t_us = v.i64();
    for (double& x : in.accel) x = v.next();
    for (double& x : in.gyro) x = v.next();
    in.gyro_saturated = static_cast<std::uint8_t>(i % 8);
    wire::ImuSample w;
    to_wire(in, kStamp, w);
    const wire::ImuSample back = through_cdr<wire::ImuSamplePubSubType>(w);
    CHECK(back == w);
    CHECK(stamp_of(back) == kStamp);
    hal::ImuSample out;
    REQUIRE(from_wire(back, out));
    CHECK(out.t_us == in.t_us);
    CHECK(same_bits(out.accel, in.accel));
    CHECK(same_bits(out.gyro, in.gyro));
    CHECK(out.gyro_saturated == in.gyro_saturated);
  }
}

TEST_CASE("IR events and valve commands round-trip exactly", "[hil][convert]") {
  Values v;
  for (int src = 1; src <= hal::kMaxSpheres; ++src) {
    hal::IrEvent in{v.i64(), static_cast<std::int8_t>(src)};
    wire::IrEvent w;
    to_wire(in, kStamp, w);
    const wire::IrEvent back = through_cdr<wire::IrEventPubSubType>(w);
    CHECK(stamp_of(back) == kStamp);
    hal::IrEvent out;
    REQUIRE(from_wire(back, out));
    CHECK(out.t_us == in.t_us);
    CHECK(out.source == in.source);
  }
  for (std::uint16_t mask : {std::uint16_t{0}, std::uint16_t{0x0FFF}, std::uint16_t{0x0A5A}, std::uint16_t{1}}) {
    hal::ValveCommand in{v.i64(), mask};
    wire::ValveCommand w;
    to_wire(in, kStamp, w);
    const wire::ValveCommand back = through_cdr<wire::ValveCommandPubSubType>(w);
    CHECK(stamp_of(back) == kStamp);
    hal::ValveCommand out;
    REQUIRE(from_wire(back, out));
    CHECK(out.at_ms == in.at_ms);
    CHECK(out.open_mask == in.open_mask);
  }
}

TEST_CASE("a full time-of-flight frame round-trips exactly", "[hil][convert]") {
  Values v;
  hal::TofFrame in;
  in.flash_t_us = v.i64();
  for (int tx = 0; tx < hal::kTransmitters; ++tx)
    for (int f = 0; f < hal::kFaces; ++f) {
      for (double& x : in.tof[tx][f]) x = v.next();
      in.valid[tx][f] = static_cast<std::uint8_t>((tx * hal::kFaces + f) % 16);  // every 4-bit pattern
    }
  wire::TofFrame w;
  to_wire(in, kStamp, w);
  const wire::TofFrame back = through_cdr<wire::TofFramePubSubType>(w);
  CHECK(back == w);
  CHECK(stamp_of(back) == kStamp);
  hal::TofFrame out;
  REQUIRE(from_wire(back, out));
  CHECK(out.flash_t_us == in.flash_t_us);
  CHECK(std::memcmp(&out.tof, &in.tof, sizeof in.tof) == 0);  // all 8*6*4 doubles, bit for bit
  CHECK(out.valid == in.valid);
}

TEST_CASE("a radio packet with a 64-byte payload round-trips exactly, an oversize one is refused", "[hil][convert]") {
  hal::RadioPacket in;
  in.channel = hal::Channel::STL;
  in.from = 3;
  in.to_mask = static_cast<std::uint8_t>(hal::kGroundMask | hal::sphere_mask(1) | hal::sphere_mask(2));
  in.length = hal::RadioPacket::kMaxPayload;
  in.sent_us = -42;
  for (int i = 0; i < hal::RadioPacket::kMaxPayload; ++i) in.payload[i] = static_cast<std::uint8_t>(255 - 3 * i);

  wire::RadioPacket w;
  REQUIRE(to_wire(in, kStamp, w));
  const wire::RadioPacket back = through_cdr<wire::RadioPacketPubSubType>(w);
  CHECK(stamp_of(back) == kStamp);
  hal::RadioPacket out;
  REQUIRE(from_wire(back, out));
  CHECK(out.channel == in.channel);
  CHECK(out.from == in.from);
  CHECK(out.to_mask == in.to_mask);
  CHECK(out.length == in.length);
  CHECK(out.sent_us == in.sent_us);
  CHECK(out.payload == in.payload);

  SECTION("bytes past length travel too (the whole array is copied)") {
    in.length = 3;
    REQUIRE(to_wire(in, kStamp, w));
    REQUIRE(from_wire(through_cdr<wire::RadioPacketPubSubType>(w), out));
    CHECK(out.length == 3);
    CHECK(out.payload == in.payload);
  }
  SECTION("HAL -> wire refuses a length over 64 and leaves the sample untouched") {
    wire::RadioPacket sentinel;
    sentinel.seq(77);
    wire::RadioPacket target = sentinel;
    for (std::uint16_t bad : {std::uint16_t{65}, std::uint16_t{1000}, std::uint16_t{0xFFFF}}) {
      in.length = bad;
      CHECK_FALSE(to_wire(in, kStamp, target));
      CHECK(target == sentinel);
    }
  }
  SECTION("wire -> HAL refuses a length over 64 (a rogue publisher) and leaves the packet untouched") {
    wire::RadioPacket rogue = w;
    rogue.length(65);
    hal::RadioPacket target;
    target.sent_us = 1234;
    CHECK_FALSE(from_wire(through_cdr<wire::RadioPacketPubSubType>(rogue), target));
    CHECK(target.sent_us == 1234);
    CHECK(target.length == 0);
  }
  SECTION("unknown channel, sender or destination bits are refused both ways") {
    hal::RadioPacket bad = in;
    bad.channel = static_cast<hal::Channel>(2);
    CHECK_FALSE(to_wire(bad, kStamp, w));
    bad = in;
    bad.from = hal::kMaxSpheres + 1;
    CHECK_FALSE(to_wire(bad, kStamp, w));
    bad = in;
    bad.to_mask = 0x10;
    CHECK_FALSE(to_wire(bad, kStamp, w));
    wire::RadioPacket rogue = w;
    rogue.channel(7);
    CHECK_FALSE(from_wire(rogue, out));
    rogue = w;
    rogue.from(9);
    CHECK_FALSE(from_wire(rogue, out));
    rogue = w;
    rogue.to_mask(0x80);
    CHECK_FALSE(from_wire(rogue, out));
  }
}

TEST_CASE("wire -> HAL refuses samples no hardware could produce", "[hil][convert]") {
  hal::ImuSample imu;
  wire::ImuSample wi;
  to_wire(hal::ImuSample{}, kStamp, wi);
  REQUIRE(from_wire(wi, imu));
  wire::ImuSample bad = wi;
  bad.accel()[1] = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(from_wire(bad, imu));
  bad = wi;
  bad.gyro()[2] = -std::numeric_limits<double>::infinity();
  CHECK_FALSE(from_wire(bad, imu));
  bad = wi;
  bad.gyro_saturated(0x08);
  CHECK_FALSE(from_wire(bad, imu));

  hal::IrEvent ir;
  wire::IrEvent we;
  for (int src : {0, -1, hal::kMaxSpheres + 1}) {
    we.source(static_cast<std::int8_t>(src));
    CHECK_FALSE(from_wire(we, ir));
  }

  hal::TofFrame tof;
  wire::TofFrame wt;
  REQUIRE(from_wire(wt, tof));
  wt.valid()[7][5] = 0x10;  // a fifth receiver
  CHECK_FALSE(from_wire(wt, tof));
  wt.valid()[7][5] = 0x04;
  wt.tof()[7][5][2] = std::numeric_limits<double>::infinity();  // marked valid
  CHECK_FALSE(from_wire(wt, tof));
  wt.tof()[7][5][2] = 0.0;
  wt.tof()[7][5][3] = std::numeric_limits<double>::quiet_NaN();  // not marked valid: ignored
  CHECK(from_wire(wt, tof));

  hal::ValveCommand valves;
  wire::ValveCommand wv;
  wv.open_mask(0x1000);  // a thirteenth thruster
  CHECK_FALSE(from_wire(wv, valves));
}

TEST_CASE("the samples without a HAL counterpart survive CDR exactly", "[hil][convert]") {
  Values v;
  wire::Heartbeat hb;
  hb.sphere(3);
  hb.seq(99);
  hb.onboard_ms(v.i64());
  CHECK(through_cdr<wire::HeartbeatPubSubType>(hb) == hb);

  wire::Status st;
  st.sphere(1);
  st.seq(5);
  st.onboard_ms(12345);
  st.phase(3);
  st.test(2);
  st.maneuver(4);
  st.flags(0x3FF);
  st.position_error(0.0123);
  st.propellant_fraction(-1.0);
  st.battery_fraction(0.5);
  CHECK(through_cdr<wire::StatusPubSubType>(st) == st);

  wire::Telemetry t;
  t.sphere(2);
  t.seq(7);
  t.time(v.next());
  t.command_ms(v.i64());
  t.test_time(v.next());
  t.maneuver_time(v.next());
  t.test(1);
  t.maneuver(2);
  t.phase(4);
  t.flags(0xFFFFFFFFU);
  for (double& x : t.estimate()) x = v.next();
  for (double& x : t.target()) x = v.next();
  for (double& x : t.error()) x = v.next();
  for (double& x : t.control()) x = v.next();
  for (std::int16_t& x : t.on_ms()) x = static_cast<std::int16_t>(v.u8() - 128);
  for (std::uint32_t& x : t.overruns()) x = static_cast<std::uint32_t>(v.i64());
  t.reacquisitions(3);
  t.has_truth(true);
  for (double& x : t.truth()) x = v.next();
  const wire::Telemetry tb = through_cdr<wire::TelemetryPubSubType>(t);
  CHECK(tb == t);
  CHECK(same_bits(tb.estimate(), t.estimate()));
  CHECK(same_bits(tb.truth(), t.truth()));

  wire::Truth tr;
  tr.sphere(1);
  tr.seq(1);
  tr.stamp_ms(10);
  tr.time(0.01);
  for (double& x : tr.state()) x = v.next();
  CHECK(through_cdr<wire::TruthPubSubType>(tr) == tr);

  wire::Grant g;
  g.sphere(2);
  g.seq(3);
  g.grant_until_ms(40);
  g.imu_seq(4);
  g.ir_seq(1);
  g.tof_seq(1);
  g.radio_seq(2);
  g.end_of_run(true);
  CHECK(through_cdr<wire::GrantPubSubType>(g) == g);

  wire::Report r;
  r.sphere(2);
  r.seq(3);
  r.reached_ms(40);
  r.next_ms(kNoNextAction);
  r.valve_seq(9);
  r.ir_flash_seq(1);
  r.radio_seq(2);
  r.telemetry_seq(1);
  const wire::Report rb = through_cdr<wire::ReportPubSubType>(r);
  CHECK(rb == r);
  CHECK(rb.next_ms() == kNoNextAction);

  wire::IrFlashRequest f;
  f.sphere(1);
  f.seq(2);
  f.stamp_ms(3);
  CHECK(through_cdr<wire::IrFlashRequestPubSubType>(f) == f);
}

TEST_CASE("topic names: one per stream and node, the ground has only its radio and sync topics", "[hil][topics]") {
  CHECK(topic_name(Stream::imu, 1) == "spheres/s1/imu");
  CHECK(topic_name(Stream::telemetry, 3) == "spheres/s3/telemetry");
  CHECK(topic_name(Stream::radio_tx, kGround) == "spheres/ground/radio_tx");
  CHECK(topic_name(Stream::radio_rx, kGround) == "spheres/ground/radio_rx");
  CHECK_THROWS_AS(topic_name(Stream::imu, kGround), std::invalid_argument);
  CHECK_THROWS_AS(topic_name(Stream::valves, kGround), std::invalid_argument);
  CHECK_THROWS_AS(topic_name(Stream::imu, hal::kMaxSpheres + 1), std::invalid_argument);
  CHECK_THROWS_AS(topic_name(Stream::imu, -1), std::invalid_argument);

  std::set<std::string> names;
  int count = 0;
  for (int node = 0; node <= hal::kMaxSpheres; ++node)
    for (int i = 0; i < kStreamCount; ++i) {
      const auto s = static_cast<Stream>(i);
      if (!stream_exists(s, node)) continue;
      names.insert(topic_name(s, node));
      ++count;
    }
  CHECK(count == 3 * kStreamCount + 5);
  CHECK(topic_name(Stream::heartbeat, kPlant) == "spheres/plant/heartbeat");
  CHECK_FALSE(stream_exists(Stream::imu, kPlant));
  CHECK_THROWS_AS(topic_name(Stream::grant, kPlant), std::invalid_argument);
  CHECK(names.size() == static_cast<std::size_t>(count));
}

TEST_CASE("the QoS table: reliable everywhere, MANUAL_BY_TOPIC heartbeats, latest status for late joiners",
          "[hil][qos]") {
  for (int i = 0; i < kStreamCount; ++i) {
    const auto s = static_cast<Stream>(i);
    const TopicQos q = default_qos(s);
    INFO(stream_name(s));
    CHECK(q.reliability == Reliability::reliable);
    CHECK(q.history == History::keep_last);
    CHECK(q.depth >= 1);
    CHECK(q.liveliness_lease_ms == (s == Stream::heartbeat ? kHeartbeatLeaseMs : 0));
    CHECK(q.durability == (s == Stream::status || s == Stream::summary ? Durability::transient_local : Durability::volatile_));
    for (Transport t : {Transport::shm, Transport::udp}) {
      const auto w = make_writer_qos(q, t);
      const auto r = make_reader_qos(q, t);
      CHECK(w.reliability().kind == r.reliability().kind);
      CHECK(w.durability().kind == r.durability().kind);
      CHECK(w.liveliness().kind == r.liveliness().kind);
      CHECK(w.liveliness().lease_duration == r.liveliness().lease_duration);
      CHECK(w.history().depth == q.depth);
      CHECK(w.resource_limits().max_samples == q.depth);
      const auto off = eprosima::fastdds::dds::DataSharingKind::OFF;
      CHECK((w.data_sharing().kind() == off) == (t == Transport::udp));
      CHECK((r.data_sharing().kind() == off) == (t == Transport::udp));
    }
  }
  CHECK(make_writer_qos(default_qos(Stream::heartbeat), Transport::shm).liveliness().kind ==
        eprosima::fastdds::dds::MANUAL_BY_TOPIC_LIVELINESS_QOS);
  CHECK(kHeartbeatPeriodMs * 3 <= kHeartbeatLeaseMs);
}
