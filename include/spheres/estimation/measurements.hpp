// The global element's measurements as PADS sees them (Section 3.2.2, 3.4.3): ranges of one IR
// flash indexed [transmitter][face][receiver], the transmitters they came from, and steps 1–2 of
// Section 3.5. Everything here is fixed-size: the real-time paths never allocate.
#pragma once

#include <array>
#include <cstdint>

#include "spheres/hal/types.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/model/state.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::estimation {

constexpr int kTx = hal::kTransmitters;            ///< 5 wall beacons, then spheres 1..3
constexpr int kFaces = hal::kFaces;
constexpr int kRx = hal::kReceiversPerFace;
constexpr int kMaxRanges = kTx * kFaces * kRx;     ///< 192

/// Kept / discarded counts of one step.
struct StepCount {
  int kept = 0;
  int rejected = 0;
};

/// The ranges of one global update. A bit in `mask` marks a range still kept by the logic filters.
struct RangeSet {
  hal::Micros flash_t_us = 0;
  double speed_of_sound = 0.0;  ///< [m/s] used in step 1
  std::array<std::array<std::array<double, kRx>, kFaces>, kTx> range{};  ///< [m]
  std::array<std::array<std::uint8_t, kFaces>, kTx> mask{};

  bool has(int t, int f, int r) const { return ((mask[t][f] >> r) & 1U) != 0; }
  void keep(int t, int f, int r) { mask[t][f] = static_cast<std::uint8_t>(mask[t][f] | (1U << r)); }
  void drop(int t, int f, int r) { mask[t][f] = static_cast<std::uint8_t>(mask[t][f] & ~(1U << r)); }
  void drop_face(int t, int f) { mask[t][f] = 0; }
  int count(int t, int f) const;
  int count(int t) const;
  int count() const;
};

/// Where the ultrasound of each transmitter comes from: the wall beacons from the testbed, the
/// spheres' own transmitters from their shared states (when known).
struct Transmitters {
  std::array<Vec3, kTx> position;    ///< t_j, global [m]
  std::array<Vec3, kTx> pointing;    ///< τ_j, unit, global
  std::array<double, kTx> ping_delay{};  ///< [s] after the IR flash (Fig. 3-2)
  std::array<double, kTx> timing_offset{};  ///< [s] the pulse leaves this late after its slot (calibrated)
  std::array<bool, kTx> known{};

  Transmitters();
  /// Beacons 0..4 from the testbed; sphere transmitters unknown, with their ping slots.
  static Transmitters from_testbed(const Testbed& testbed);
};

/// Step 1 (Section 3.5): "read in ultrasound times of flight and multiply by the speed of sound".
/// Transmitters `first_tx` .. `last_tx` (inclusive) are read. A flagged time of flight that is NaN,
/// infinite or negative is discarded (counted as rejected) rather than turned into a range.
StepCount tof_to_ranges(const hal::TofFrame& frame, double speed_of_sound, RangeSet& out, int first_tx = 0,
                        int last_tx = kTx - 1);
/// The same, first taking each transmitter's timing offset off its times of flight (a calibrated
/// layout's Beacon::timing_offset): range = (tof − offset) · c.
StepCount tof_to_ranges(const hal::TofFrame& frame, double speed_of_sound, const Transmitters& tx, RangeSet& out,
                        int first_tx = 0, int last_tx = kTx - 1);

/// Step 2: keep ranges between `min` and `max` (20–290 cm) against echoes and multipath.
StepCount range_gate(RangeSet& ranges, double min, double max);

/// When the ultrasound of transmitter `tx` reached the sphere: ping (flash + slot delay + timing
/// offset) plus the mean time of flight of its kept ranges. Falls back to the ping time when none is kept.
hal::Micros reception_time_us(const RangeSet& ranges, const Transmitters& tx, int t);

/// Receiver h of a face, body frame: σ_hi of Eq. 3.59.
inline const Vec3& receiver_body(const VehicleModel& v, int face, int rx) {
  return v.faces[static_cast<std::size_t>(face)].receivers_body[static_cast<std::size_t>(rx)];
}
inline int receivers_on(const VehicleModel& v, int face) {
  const int n = static_cast<int>(v.faces[static_cast<std::size_t>(face)].receivers_body.size());
  return n < kRx ? n : kRx;
}
inline int face_count(const VehicleModel& v) {
  const int n = static_cast<int>(v.faces.size());
  return n < kFaces ? n : kFaces;
}

/// Eq. 3.59–3.61: the error-free range from receiver σ (body) of a sphere at r with attitude q to
/// a transmitter at t.
inline double expected_range(const Vec3& r, const Quaternion& q, const Vec3& sigma, const Vec3& t) {
  return (t - r - theta(q).transpose() * sigma).norm();
}

bool all_finite(const State& s);

}  // namespace spheres::estimation
