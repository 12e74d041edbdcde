// libFuzzer target: the radio protocol decoder (exec::decode) on one received hal::RadioPacket.
// Input of at most kMaxPayload bytes: the payload, its size the packet length (what arrives);
// longer input: a 2-byte little-endian length field (any value, also past kMaxPayload) and then
// the payload bytes. A packet decode() accepts must encode back to the very same length and
// payload bytes (the message layout is exact, radio_protocol.hpp); a difference traps.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "spheres/executive/radio_protocol.hpp"
#include "spheres/hal/types.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using spheres::hal::RadioPacket;
  constexpr auto kMax = static_cast<std::size_t>(RadioPacket::kMaxPayload);
  RadioPacket p;
  if (size <= kMax) {
    p.length = static_cast<std::uint16_t>(size);
    std::copy(data, data + size, p.payload.begin());
  } else {
    p.length = static_cast<std::uint16_t>(data[0] | (data[1] << 8));
    const std::size_t n = std::min(size - 2, kMax);
    std::copy(data + 2, data + 2 + n, p.payload.begin());
  }
  const auto m = spheres::exec::decode(p);
  if (!m) return 0;
  RadioPacket again;
  spheres::exec::encode(*m, again);
  if (again.length != p.length || std::memcmp(again.payload.data(), p.payload.data(), p.length) != 0)
    __builtin_trap();  // decode and encode disagree on an accepted message
  return 0;
}
