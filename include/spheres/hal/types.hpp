// Data that crosses the flight computer's hardware boundary (docs/DESIGN.md §2–3). Plain fixed-size
// structs: no heap, trivially copyable, so they can sit in lock-free rings and go over DDS as-is.
// No plant type appears here.
#pragma once

#include <array>
#include <cstdint>
#include <type_traits>

namespace spheres::hal {

using Millis = std::int64_t;  ///< onboard clock [ms since power-on] (the 1 kHz propulsion tick)
using Micros = std::int64_t;  ///< onboard clock [µs since power-on], for sensor time stamps

constexpr int kThrusters = 12;
constexpr int kFaces = 6;
constexpr int kReceiversPerFace = 4;      ///< flight: 4 (prototype uses the first 3)
constexpr int kBeacons = 5;               ///< wall beacons (Section 3.2.2)
constexpr int kMaxSpheres = 3;
/// Ultrasonic transmitters heard after a flash: the wall beacons, then one per sphere.
constexpr int kTransmitters = kBeacons + kMaxSpheres;

/// Valve states for the 12 thrusters, applied by the propulsion hardware at millisecond `at_ms`.
/// Bit i (0-based) is thruster i+1. `open_for_ms[i]` > 0 arms the valve driver's own close timer:
/// an open valve closes by itself at at_ms + open_for_ms[i] unless a later command says otherwise,
/// so a pulse ends on time even when the propulsion tick that would close it runs late (a host
/// stall). 0 with the bit set: open until the next command. The timer counts from the
/// tick the command took effect, so a late opening shifts its pulse whole; a closing command at or
/// after the pulse's commanded close then leaves the valve to its timer, an earlier one closes it
/// at once (the pulse is cut).
struct ValveCommand {
  Millis at_ms = 0;
  std::uint16_t open_mask = 0;
  std::array<std::int32_t, kThrusters> open_for_ms{};
  bool is_open(int thruster_id) const { return (open_mask >> (thruster_id - 1)) & 1U; }
};

/// One IMU sample (Section 3.2.1): three single-axis accelerometers at their mounting points and
/// three rate gyros, each along its own axis.
struct ImuSample {
  Micros t_us = 0;
  std::array<double, 3> accel{};  ///< specific force along each accelerometer axis [m/s²]
  std::array<double, 3> gyro{};   ///< body rate along each gyro axis [rad/s]
  std::uint8_t gyro_saturated = 0;  ///< bit i: gyro i hit its range (±50°/s)
};

/// The PADS infrared synchronisation flash was received (Fig. 3-2).
struct IrEvent {
  Micros t_us = 0;       ///< reception time, onboard clock
  std::int8_t source = 0;  ///< sphere id (1..3) of the PADS master that flashed
};

/// Times of flight after one IR flash, [transmitter][face][receiver]. Transmitters 0..4 are the
/// wall beacons, 5..7 the inter-sphere transmitters of spheres 1..3. A time of flight is measured
/// from the transmitter's ping (IR reception + its slot delay) to threshold detection.
struct TofFrame {
  Micros flash_t_us = 0;  ///< IR reception time of the flash these belong to
  std::array<std::array<std::array<double, kReceiversPerFace>, kFaces>, kTransmitters> tof{};  ///< [s]
  std::array<std::array<std::uint8_t, kFaces>, kTransmitters> valid{};  ///< bit r: receiver r heard it
  bool is_valid(int tx, int face, int rx) const { return (valid[tx][face] >> rx) & 1U; }
};

enum class Channel : std::uint8_t { STS = 0, STL = 1 };  ///< sphere-to-sphere, sphere-to-laptop

/// A radio packet. Destination mask bit 0 = ground (laptop), bit k = sphere k (1..3).
struct RadioPacket {
  static constexpr int kMaxPayload = 64;
  Channel channel = Channel::STS;
  std::uint8_t from = 0;          ///< 0 = ground, 1..3 = sphere
  std::uint8_t to_mask = 0;
  std::uint16_t length = 0;       ///< payload bytes used
  Micros sent_us = 0;             ///< sender's clock
  std::array<std::uint8_t, kMaxPayload> payload{};
};

constexpr std::uint8_t kGroundMask = 0x01;
constexpr std::uint8_t sphere_mask(int id) { return static_cast<std::uint8_t>(1U << id); }

static_assert(std::is_trivially_copyable_v<ImuSample>);
static_assert(std::is_trivially_copyable_v<TofFrame>);
static_assert(std::is_trivially_copyable_v<RadioPacket>);

}  // namespace spheres::hal
