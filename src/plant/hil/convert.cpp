// HAL <-> wire conversions, topic names and QoS of the HIL wires (include/spheres/hil/convert.hpp).
#include "spheres/hil/convert.hpp"

#include <cmath>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace spheres::hil {

// The IDL's sizes are the HAL's: a change on one side must not compile until the other follows.
static_assert(wire::kThrusters == hal::kThrusters);
static_assert(wire::kFaces == hal::kFaces);
static_assert(wire::kReceiversPerFace == hal::kReceiversPerFace);
static_assert(wire::kTransmitters == hal::kTransmitters);
static_assert(wire::kMaxPayload == hal::RadioPacket::kMaxPayload);
static_assert(hal::kMaxSpheres <= 7, "radio to_mask is an octet: ground + spheres");
// The arrays of the generated classes are the HAL's arrays (the IDL writes their bounds as numbers).
template <class A, class B>
constexpr bool same_type = std::is_same_v<std::decay_t<A>, std::decay_t<B>>;
template <class A>
constexpr std::size_t array_size = std::tuple_size_v<std::decay_t<A>>;
static_assert(same_type<decltype(std::declval<wire::ImuSample>().accel()), decltype(hal::ImuSample::accel)>);
static_assert(same_type<decltype(std::declval<wire::ImuSample>().gyro()), decltype(hal::ImuSample::gyro)>);
static_assert(same_type<decltype(std::declval<wire::TofFrame>().tof()), decltype(hal::TofFrame::tof)>);
static_assert(same_type<decltype(std::declval<wire::TofFrame>().valid()), decltype(hal::TofFrame::valid)>);
static_assert(
    same_type<decltype(std::declval<wire::RadioPacket>().payload()), decltype(hal::RadioPacket::payload)>);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().estimate())> == wire::kStateSize);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().target())> == wire::kStateSize);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().error())> == wire::kStateSize);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().truth())> == wire::kStateSize);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().control())> == wire::kControlSize);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().on_ms())> == wire::kThrusters);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().overruns())> == wire::kTasks);
static_assert(array_size<decltype(std::declval<wire::Telemetry>().skipped())> == wire::kTasks);
static_assert(array_size<decltype(std::declval<wire::Truth>().state())> == wire::kStateSize);

namespace {

template <class W>
void set_stamp(W& out, const Stamp& s) {
  out.sphere(s.node);
  out.seq(s.seq);
  out.stamp_ms(s.stamp_ms);
}

template <std::size_t N>
bool all_finite(const std::array<double, N>& a) {
  for (double x : a)
    if (!std::isfinite(x)) return false;
  return true;
}

constexpr unsigned kNodeBits = (1U << (hal::kMaxSpheres + 1)) - 1U;  // ground + spheres
constexpr unsigned kThrusterBits = (1U << hal::kThrusters) - 1U;
constexpr std::int32_t kMaxOnTimeMs = 1000000;  // the propulsion task's own clamp
constexpr unsigned kReceiverBits = (1U << hal::kReceiversPerFace) - 1U;
constexpr unsigned kGyroBits = 0x7U;

bool valid_channel(unsigned c) {
  return c == static_cast<unsigned>(hal::Channel::STS) || c == static_cast<unsigned>(hal::Channel::STL);
}

// The radio checks shared by both directions.
bool radio_ok(unsigned length, unsigned channel, unsigned from, unsigned to_mask) {
  return length <= static_cast<unsigned>(hal::RadioPacket::kMaxPayload) && valid_channel(channel) &&
         valid_node(static_cast<int>(from)) && (to_mask & ~kNodeBits) == 0U;
}

}  // namespace

// ---- HAL -> wire --------------------------------------------------------------------------------

void to_wire(const hal::ImuSample& in, const Stamp& stamp, wire::ImuSample& out) {
  set_stamp(out, stamp);
  out.t_us(in.t_us);
  out.accel(in.accel);
  out.gyro(in.gyro);
  out.gyro_saturated(in.gyro_saturated);
}

void to_wire(const hal::IrEvent& in, const Stamp& stamp, wire::IrEvent& out) {
  set_stamp(out, stamp);
  out.t_us(in.t_us);
  out.source(in.source);
}

void to_wire(const hal::TofFrame& in, const Stamp& stamp, wire::TofFrame& out) {
  set_stamp(out, stamp);
  out.flash_t_us(in.flash_t_us);
  out.tof(in.tof);
  out.valid(in.valid);
}

void to_wire(const hal::ValveCommand& in, const Stamp& stamp, wire::ValveCommand& out) {
  set_stamp(out, stamp);
  out.at_ms(in.at_ms);
  out.open_mask(in.open_mask);
  for (std::size_t j = 0; j < in.open_for_ms.size(); ++j) out.open_for_ms()[j] = in.open_for_ms[j];
  out.cancel(false);
}

bool to_wire(const hal::RadioPacket& in, const Stamp& stamp, wire::RadioPacket& out) {
  if (!radio_ok(in.length, static_cast<unsigned>(in.channel), in.from, in.to_mask)) return false;
  set_stamp(out, stamp);
  out.channel(static_cast<std::uint8_t>(in.channel));
  out.from(in.from);
  out.to_mask(in.to_mask);
  out.length(in.length);
  out.sent_us(in.sent_us);
  out.payload(in.payload);  // all 64 bytes: the round trip is exact past `length` too
  return true;
}

// ---- wire -> HAL --------------------------------------------------------------------------------

bool from_wire(const wire::ImuSample& in, hal::ImuSample& out) {
  if (!all_finite(in.accel()) || !all_finite(in.gyro()) || (in.gyro_saturated() & ~kGyroBits) != 0U)
    return false;
  out.t_us = in.t_us();
  out.accel = in.accel();
  out.gyro = in.gyro();
  out.gyro_saturated = in.gyro_saturated();
  return true;
}

bool from_wire(const wire::IrEvent& in, hal::IrEvent& out) {
  if (!valid_sphere(in.source())) return false;
  out.t_us = in.t_us();
  out.source = in.source();
  return true;
}

bool from_wire(const wire::TofFrame& in, hal::TofFrame& out) {
  const auto& tof = in.tof();
  const auto& valid = in.valid();
  for (std::size_t tx = 0; tx < valid.size(); ++tx) {
    for (std::size_t f = 0; f < valid[tx].size(); ++f) {
      const unsigned bits = valid[tx][f];
      if ((bits & ~kReceiverBits) != 0U) return false;
      for (std::size_t r = 0; r < tof[tx][f].size(); ++r)
        if (((bits >> r) & 1U) != 0U && !std::isfinite(tof[tx][f][r])) return false;
    }
  }
  out.flash_t_us = in.flash_t_us();
  out.tof = tof;
  out.valid = valid;
  return true;
}

bool from_wire(const wire::ValveCommand& in, hal::ValveCommand& out) {
  if ((in.open_mask() & ~kThrusterBits) != 0U) return false;
  for (std::int32_t ms : in.open_for_ms())
    if (ms < 0 || ms > kMaxOnTimeMs) return false;
  out.at_ms = in.at_ms();
  out.open_mask = in.open_mask();
  for (std::size_t j = 0; j < out.open_for_ms.size(); ++j) out.open_for_ms[j] = in.open_for_ms()[j];
  return true;
}

bool from_wire(const wire::RadioPacket& in, hal::RadioPacket& out) {
  if (!radio_ok(in.length(), in.channel(), in.from(), in.to_mask())) return false;
  out.channel = static_cast<hal::Channel>(in.channel());
  out.from = in.from();
  out.to_mask = in.to_mask();
  out.length = in.length();
  out.sent_us = in.sent_us();
  out.payload = in.payload();
  return true;
}

// ---- topics -------------------------------------------------------------------------------------

const char* stream_name(Stream s) {
  switch (s) {
    case Stream::imu: return "imu";
    case Stream::ir: return "ir";
    case Stream::tof: return "tof";
    case Stream::radio_rx: return "radio_rx";
    case Stream::grant: return "grant";
    case Stream::truth: return "truth";
    case Stream::valves: return "valves";
    case Stream::ir_flash: return "ir_flash";
    case Stream::radio_tx: return "radio_tx";
    case Stream::report: return "report";
    case Stream::heartbeat: return "heartbeat";
    case Stream::status: return "status";
    case Stream::telemetry: return "telemetry";
    case Stream::summary: return "summary";
  }
  return "?";
}

const char* stream_type_name(Stream s) {
  switch (s) {
    case Stream::imu: return "spheres::hil::wire::ImuSample";
    case Stream::ir: return "spheres::hil::wire::IrEvent";
    case Stream::tof: return "spheres::hil::wire::TofFrame";
    case Stream::radio_rx:
    case Stream::radio_tx: return "spheres::hil::wire::RadioPacket";
    case Stream::grant: return "spheres::hil::wire::Grant";
    case Stream::truth: return "spheres::hil::wire::Truth";
    case Stream::valves: return "spheres::hil::wire::ValveCommand";
    case Stream::ir_flash: return "spheres::hil::wire::IrFlashRequest";
    case Stream::report: return "spheres::hil::wire::Report";
    case Stream::heartbeat: return "spheres::hil::wire::Heartbeat";
    case Stream::status: return "spheres::hil::wire::Status";
    case Stream::telemetry: return "spheres::hil::wire::Telemetry";
    case Stream::summary: return "spheres::hil::wire::Summary";
  }
  return "?";
}

bool stream_exists(Stream s, int node) {
  if (valid_sphere(node)) return true;
  if (node == kPlant) return s == Stream::heartbeat;
  if (node != kGround) return false;
  switch (s) {
    case Stream::radio_rx:
    case Stream::radio_tx:
    case Stream::grant:
    case Stream::report:
    case Stream::heartbeat: return true;
    default: return false;
  }
}

std::string topic_name(Stream s, int node) {
  if (!stream_exists(s, node))
    throw std::invalid_argument(std::string("no HIL topic ") + stream_name(s) + " for node " + std::to_string(node));
  const std::string prefix = node == kGround  ? std::string("spheres/ground/")
                             : node == kPlant ? std::string("spheres/plant/")
                                              : "spheres/s" + std::to_string(node) + "/";
  return prefix + stream_name(s);
}

// ---- QoS (the table in src/plant/hil/README.md says why) ----------------------------------------

TopicQos default_qos(Stream s) {
  TopicQos q;  // reliable, keep_last, volatile, automatic liveliness, 100 ms RTPS heartbeat
  switch (s) {
    case Stream::imu: q.depth = 256; break;
    case Stream::ir: q.depth = 32; break;
    case Stream::tof: q.depth = 32; break;
    case Stream::radio_rx: q.depth = 64; break;
    case Stream::grant: q.depth = 8; break;
    case Stream::truth: q.depth = 256; break;
    case Stream::valves: q.depth = 256; break;
    case Stream::ir_flash: q.depth = 32; break;
    case Stream::radio_tx: q.depth = 64; break;
    case Stream::report: q.depth = 8; break;
    case Stream::heartbeat:
      q.depth = 1;
      q.liveliness_lease_ms = kHeartbeatLeaseMs;
      break;
    case Stream::status:
      q.depth = 1;
      q.durability = Durability::transient_local;
      break;
    case Stream::telemetry: q.depth = 1024; break;
    case Stream::summary:
      q.depth = 1;
      q.durability = Durability::transient_local;
      break;
  }
  return q;
}

}  // namespace spheres::hil
