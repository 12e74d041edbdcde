// Thruster fault detection from the IMU (fault detection kept apart from estimation and control,
// as Astrobee's FDIR is): the wrench the accelerometers and gyros measure over a short window,
// against the wrench the valve commands should have produced. A residual that one thruster's
// wrench explains — the same thruster for `persist_windows` windows in a row — is a fault: with
// the sign of that thruster's column a thruster that pushes uncommanded (stuck open), against it
// one that is commanded and does not push (stuck closed, or far weaker than its nominal thrust).
//
// The measured wrench, body frame about the centre of mass: each accelerometer i reads
// e_i · (a + α × r_i + ω × (ω × r_i)) at its offset r_i (Section 3.2.1: they sit off the centre),
// so a = the mean readings less the rotational terms, with ω the window's mean rate and α the
// change of the rate between the window's halves; F = m a, T = J α + ω × J ω (Euler). The
// commanded one: Σ_j E_j · (thrust time of j)/window, E = the 6×12 effectiveness (Section 2.3.3),
// thrust time = valve-open time less the solenoid delay τ per opening (Eq. 2.3). On the lab table
// (planar) only the x, y force and the z torque count: the glass carries the rest, and the air
// carriage rides along (its mass and yaw inertia). What stays in the residual for long (a bias,
// the glass's tilt) is learnt slowly in windows that match no thruster and taken out.
//
// Real time: no allocation after construction; the PADS task feeds it the IMU samples it pops.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "spheres/hal/types.hpp"
#include "spheres/math/types.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::exec {

enum class ThrusterFaultKind : std::uint8_t { StuckOpen, StuckClosed };
const char* thruster_fault_name(ThrusterFaultKind k);  ///< "stuck open" | "stuck closed"

struct ThrusterFault {
  int thruster = 0;  ///< 1..12
  ThrusterFaultKind kind = ThrusterFaultKind::StuckOpen;
  hal::Micros detected_us = 0;  ///< onboard time of the window that confirmed it
  double strength = 0.0;        ///< the residual in units of the thruster's full wrench (≈ 1 stuck open)
};

struct FaultDetectorConfig {
  double window_s = 0.1;     ///< averaging window (10 IMU samples at 100 Hz)
  int persist_windows = 5;   ///< the same thruster this many windows in a row (0.5 s)
  double threshold = 0.6;    ///< |residual| along the thruster's wrench, in units of it (nominal flight peaks near 0.45)
  double fit = 0.5;          ///< what that thruster leaves unexplained, at most, in the same units
  bool planar = false;       ///< the lab table: force x, y and torque z only
  double extra_mass = 0.0;       ///< [kg] what rides with the sphere (the lab's air carriage)
  double extra_inertia_z = 0.0;  ///< [kg m²] its yaw inertia
  /// The residual's slow part (accelerometer bias, the lab glass's tilt and friction) is learnt
  /// with this time constant in windows that match no thruster, and taken out.
  double bias_time_s = 20.0;
};

class ThrusterFaultDetector {
 public:
  ThrusterFaultDetector(const VehicleModel& vehicle, const FaultDetectorConfig& config);

  /// One IMU sample (onboard time order).
  void add_imu(const hal::ImuSample& s);
  /// True when the samples added span a window: call end_window next.
  bool window_ready() const;
  /// Closes the window with each thruster's thrust time [s] since the previous call (from the
  /// valve commands); returns the fault once confirmed (and every later call the same one).
  std::optional<ThrusterFault> end_window(const std::array<double, kThrusterCount>& thrust_s);

  /// The last window's residual, normalised per thruster: score[j] > 0 pushes like thruster j+1.
  const std::array<double, kThrusterCount>& last_scores() const { return scores_; }
  std::uint64_t windows() const { return windows_; }
  /// The largest |score| of a thruster that fitted the residual, over every window so far: how
  /// close nominal flight came to the threshold.
  double peak_score() const { return peak_; }

 private:
  FaultDetectorConfig config_;
  Effectiveness wrench_;  // per thruster, body frame about the centre of mass, at full thrust
  Eigen::Matrix<double, 6, 1> scale_;  // 1/F0 for force, 1/T0 for torque: makes the units comparable
  Eigen::Matrix<double, 6, 1> bias_ = Eigen::Matrix<double, 6, 1>::Zero();  // the residual's slow part (scaled)
  Mat3 inertia_;
  double mass_ = 0.0;
  std::array<Vec3, 3> accel_axis_{}, accel_offset_{};

  // The window being filled.
  int n_ = 0;
  hal::Micros first_us_ = 0, last_us_ = 0;
  Vec3 accel_sum_ = Vec3::Zero();
  Vec3 rate_sum_ = Vec3::Zero();
  std::array<hal::ImuSample, 64> samples_{};  // the window's samples (for the halves' rates)

  std::array<double, kThrusterCount> scores_{};
  int candidate_ = 0;  // ±(thruster id) of the last windows' match, 0 none
  int streak_ = 0;
  std::uint64_t windows_ = 0;
  double peak_ = 0.0;
  std::optional<ThrusterFault> fault_;
};

}  // namespace spheres::exec
