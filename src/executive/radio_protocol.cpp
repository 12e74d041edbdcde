#include "spheres/executive/radio_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace spheres::exec {
namespace {

constexpr int kHeader = 5;

std::uint16_t body_length(MsgType t) {
  switch (t) {
    case MsgType::TestDone: return 0;
    case MsgType::Ready: return 1;            // the sender's maneuver u8 (ready_maneuver, 4.3.6)
    case MsgType::TerminateCommand:
    case MsgType::ForceTerminate: return 5;   // maneuver u8, time i32
    case MsgType::ForceNext: return 1;        // maneuver u8
    case MsgType::Ground: return 2;           // command u8, test u8
    case MsgType::NextIrTime: return 4;       // time i32
    case MsgType::State: return 13 * 4;       // 13 floats, Table B.1 order
  }
  return 0xFFFF;
}

bool known(std::uint8_t t) {
  switch (static_cast<MsgType>(t)) {
    case MsgType::Ready: case MsgType::TerminateCommand: case MsgType::ForceTerminate: case MsgType::ForceNext:
    case MsgType::State: case MsgType::NextIrTime: case MsgType::TestDone: case MsgType::Ground: return true;
  }
  return false;
}

void put_i32(std::uint8_t* p, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(u >> (8 * i));
}
std::int32_t get_i32(const std::uint8_t* p) {
  std::uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return static_cast<std::int32_t>(u);
}
void put_f32(std::uint8_t* p, double v) {
  const float f = static_cast<float>(v);
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  put_i32(p, static_cast<std::int32_t>(u));
}
double get_f32(const std::uint8_t* p) {
  const auto u = static_cast<std::uint32_t>(get_i32(p));
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

}  // namespace

void encode(const Message& m, hal::RadioPacket& packet) {
  std::uint8_t* p = packet.payload.data();
  p[0] = static_cast<std::uint8_t>(m.type);
  put_i32(p + 1, m.stamp_ms);
  std::uint8_t* b = p + kHeader;
  switch (m.type) {
    case MsgType::TerminateCommand:
    case MsgType::ForceTerminate:
      b[0] = m.maneuver;
      put_i32(b + 1, m.time_ms);
      break;
    case MsgType::Ready:
    case MsgType::ForceNext: b[0] = m.maneuver; break;
    case MsgType::Ground:
      b[0] = static_cast<std::uint8_t>(m.command);
      b[1] = m.test;
      break;
    case MsgType::NextIrTime: put_i32(b, m.time_ms); break;
    case MsgType::State: {
      const auto a = m.state.to_array();
      for (int i = 0; i < kStateSize; ++i) put_f32(b + 4 * i, a[static_cast<std::size_t>(i)]);
      break;
    }
    default: break;
  }
  packet.length = static_cast<std::uint16_t>(kHeader + body_length(m.type));
}

std::optional<Message> decode(const hal::RadioPacket& packet) {
  if (packet.length < kHeader || packet.length > hal::RadioPacket::kMaxPayload) return std::nullopt;
  const std::uint8_t* p = packet.payload.data();
  if (!known(p[0])) return std::nullopt;
  Message m;
  m.type = static_cast<MsgType>(p[0]);
  if (packet.length != kHeader + body_length(m.type)) return std::nullopt;
  m.stamp_ms = get_i32(p + 1);
  const std::uint8_t* b = p + kHeader;
  switch (m.type) {
    case MsgType::TerminateCommand:
    case MsgType::ForceTerminate:
      m.maneuver = b[0];
      m.time_ms = get_i32(b + 1);
      if (m.maneuver > 200) return std::nullopt;
      break;
    case MsgType::Ready:
    case MsgType::ForceNext:
      m.maneuver = b[0];
      if (m.maneuver > 200) return std::nullopt;
      break;
    case MsgType::Ground:
      if (b[0] > static_cast<std::uint8_t>(sci::GroundCommandType::PowerOff)) return std::nullopt;
      m.command = static_cast<sci::GroundCommandType>(b[0]);
      m.test = b[1];
      if (m.command == sci::GroundCommandType::BeginTest ? (m.test < 1 || m.test > 200) : m.test != 0) return std::nullopt;
      break;
    case MsgType::NextIrTime: m.time_ms = get_i32(b); break;
    case MsgType::State: {
      std::array<double, kStateSize> a{};
      for (int i = 0; i < kStateSize; ++i) {
        a[static_cast<std::size_t>(i)] = get_f32(b + 4 * i);
        if (!std::isfinite(a[static_cast<std::size_t>(i)])) return std::nullopt;
      }
      m.state = State::from_array(a);
      break;
    }
    default: break;
  }
  return m;
}

// The SCI's message types and the radio's sphere-to-sphere types are the same list, one up.
static_assert(static_cast<int>(MsgType::Ready) == sci::SciMessage::Ready + 1);
static_assert(static_cast<int>(MsgType::TerminateCommand) == sci::SciMessage::TerminateCommand + 1);
static_assert(static_cast<int>(MsgType::ForceTerminate) == sci::SciMessage::ForceTerminate + 1);
static_assert(static_cast<int>(MsgType::ForceNext) == sci::SciMessage::ForceNext + 1);
static_assert(static_cast<int>(MsgType::State) == sci::SciMessage::StateShare + 1);

bool is_sci(MsgType t) { return t >= MsgType::Ready && t <= MsgType::State; }

Message ground_message(sci::GroundCommandType command, int test, std::int32_t stamp_ms) {
  Message m;
  m.type = MsgType::Ground;
  m.command = command;
  m.test = static_cast<std::uint8_t>(command == sci::GroundCommandType::BeginTest ? test : 0);
  m.stamp_ms = stamp_ms;
  return m;
}

sci::SciMessage to_sci(const Message& m) {
  sci::SciMessage s;
  s.type = static_cast<sci::SciMessage::Type>(static_cast<int>(m.type) - 1);
  s.maneuver = m.maneuver;
  // On the wire the action time travels as one absolute test time in ms (send_terminate, B.3.4).
  s.test_time = m.time_ms * 1e-3;
  s.delay = 0.0;
  s.sent_at = m.stamp_ms * 1e-3;
  s.state = m.state;
  return s;
}

Message from_sci(const sci::SciMessage& s, std::int32_t stamp_ms) {
  Message m;
  m.type = static_cast<MsgType>(static_cast<int>(s.type) + 1);
  m.stamp_ms = stamp_ms;
  m.maneuver = static_cast<std::uint8_t>(std::clamp(s.maneuver, 0, 200));
  m.time_ms = static_cast<std::int32_t>(std::lround((s.test_time + s.delay) * 1000.0));
  m.state = s.state;
  return m;
}

}  // namespace spheres::exec
