// The output stage every mixer shares. Control allocation is split as PX4 splits it: the
// effectiveness of each thruster (thruster_mixing.hpp: E, M⁻¹, M of Section 2.3), an allocation
// that a mixer module chooses (mix_simple: the mixing matrix M; the mix_com plugin: E about the
// centre of mass, with saturation that keeps the wrench's direction), and this output stage,
// which turns thruster forces into on-times. A mixer plugin calls it instead of writing it again.
#pragma once

#include <array>

#include "spheres/math/quaternion.hpp"
#include "spheres/math/types.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::gnc {

/// The body-frame wrench of a control command [f; τ]: the global-frame force turned into body axes
/// with Θ(q) of the estimated attitude (Eq. 3.3), the body torque as commanded.
Vec6 body_wrench(const Quaternion& attitude, const Vec6& control);

/// Thruster forces into integer-millisecond on-times by pulse modulation (Eqs. 2.4/2.5), saturated
/// at the control period, with a minimum pulse as deadband. It remembers which thrusters were open
/// for the whole previous period: those have no solenoid delay in this one (Eq. 2.3).
class ThrusterOutput {
 public:
  explicit ThrusterOutput(int min_pulse_ms = 0) : min_pulse_ms_(min_pulse_ms) {}
  /// At a maneuver's start (MixerModule::reset): no thruster counts as held open.
  void reset() { held_open_.fill(false); }
  /// Forces [N] (≥ 0, one per thruster) for a control period [s] of vehicle `v`.
  std::array<int, kThrusterCount> on_times(const ThrusterVector& force, const VehicleModel& v, double period);
  /// Eq. 2.4: the largest force a thruster gives on average over one period, φ (p − τ) / p [N].
  static double saturation_force(const VehicleModel& v, double period);

 private:
  int min_pulse_ms_;
  std::array<bool, kThrusterCount> held_open_{};
};

}  // namespace spheres::gnc
