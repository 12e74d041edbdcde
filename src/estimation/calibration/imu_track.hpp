// The IMU of one sphere as the smoother uses it: each sample's mean body rate and the specific
// force at the body origin (Section 3.2.1, estimation::LeverArm), and their integral between two
// instants in the body frame of the first one — ΔR, Δv, Δp of an IMU preintegration, the gyro and
// accelerometer biases left to the smoother's own unknowns.
#pragma once

#include <vector>

#include "spheres/hal/types.hpp"
#include "spheres/math/types.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::calibration {

/// The motion of the body frame from t_a to t, in the body frame at t_a.
struct Preintegrated {
  Mat3 rotation = Mat3::Identity();  ///< ΔR: body(t) → body(t_a)
  Vec3 velocity = Vec3::Zero();      ///< Δv = ∫ ΔR f dt [m/s]
  Vec3 position = Vec3::Zero();      ///< Δp = ∫∫ ΔR f dt² [m]
  double seconds = 0.0;
  /// [m/s] 1σ of Δv that the samples cut by t_a and t leave: a cut sample is known only as a mean,
  /// so how its thrust splits across the cut is not (Σ over the cut samples of |f|·min(parts)).
  double split_sigma = 0.0;
};

class ImuTrack {
 public:
  ImuTrack(const VehicleModel& vehicle, const std::vector<hal::ImuSample>& samples);

  /// ΔR, Δv, Δp from t_a_us to each of `times_us` (ascending, all ≥ t_a_us), appended to `out`.
  /// Outside the samples the nearest one's rate and force are held.
  void integrate(hal::Micros t_a_us, const std::vector<hal::Micros>& times_us, std::vector<Preintegrated>& out) const;

  bool empty() const { return t_us_.empty(); }
  /// Samples the rate is smoothed over before it is differenced for ω̇ (odd).
  static constexpr std::size_t kSmooth = 5;
  /// [m] the farthest accelerometer from the body origin.
  double lever_arm() const { return lever_; }
  /// [s] the sample period.
  double period() const { return 1e-6 * static_cast<double>(first_period_us_); }

 private:
  /// Sample i covers (t_us_[i-1], t_us_[i]]; the first covers the period before it.
  std::vector<hal::Micros> t_us_;
  std::vector<Vec3> rate_;
  std::vector<Vec3> force_;
  hal::Micros first_period_us_ = 10000;
  double lever_ = 0.0;
};

}  // namespace spheres::calibration
