#include "spheres/executive/radio_protocol.hpp"

#include <cmath>
#include <cstring>

namespace spheres::exec {
namespace {

constexpr int kHeader = 5;

std::uint16_t body_length(MsgType t) {
  switch (t) {
    case MsgType::Ready:
    case MsgType::TestDone:
    case MsgType::PowerOn:
    case MsgType::Enable:
    case MsgType::Abort:
    case MsgType::PowerOff: return 0;
    case MsgType::TerminateCommand:
    case MsgType::ForceTerminate: return 5;   // maneuver u8, time i32
    case MsgType::ForceNext:
    case MsgType::BeginTest: return 1;        // maneuver or test u8
    case MsgType::NextIrTime: return 4;       // time i32
    case MsgType::State: return 13 * 4;       // 13 floats, Table B.1 order
  }
  return 0xFFFF;
}

bool known(std::uint8_t t) {
  switch (static_cast<MsgType>(t)) {
    case MsgType::Ready: case MsgType::TerminateCommand: case MsgType::ForceTerminate: case MsgType::ForceNext:
    case MsgType::State: case MsgType::NextIrTime: case MsgType::TestDone: case MsgType::PowerOn:
    case MsgType::Enable: case MsgType::BeginTest: case MsgType::Abort: case MsgType::PowerOff: return true;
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
    case MsgType::ForceNext: b[0] = m.maneuver; break;
    case MsgType::BeginTest: b[0] = m.test; break;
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
    case MsgType::ForceNext:
      m.maneuver = b[0];
      if (m.maneuver > 200) return std::nullopt;
      break;
    case MsgType::BeginTest:
      m.test = b[0];
      if (m.test < 1 || m.test > 200) return std::nullopt;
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

}  // namespace spheres::exec
