// The PADS local element (Section 3.2.1): three single-axis accelerometers, parallel to the body
// axes but off-centre, and three rate gyros. An accelerometer at r (body, from the centre of mass)
// senses the specific force
//   f = Θ(q) (a_cm − g) + ω̇ × r + ω × (ω × r)
// along its axis, plus bias, bias random walk and white noise. Gyros sense ω along their axes,
// saturating at ±gyro_range. On the lab table a_cm has no vertical part, so f shows the table's
// reaction, +g upward.
//
// Sampling: integrate-and-dump. Each sample is the mean of the noise-free signal over its sample
// period (the plant's 1 ms steps since the previous sample), then bias and white noise are added:
// accelerometers the mean specific force, gyros the mean rate (what an integrating sensor — or a
// box-car anti-alias filter matched to the sample period — delivers: no thruster pulse can alias
// into a 100 Hz sample, and the attitude increment ∫ω dt over a period is exact to first order).
// Per 1 ms step the specific force uses the step's mean accelerations (the world's a_cm and ω̇),
// the midpoint rate (ω₀ + ω₁)/2 and the midpoint attitude; a gyro's signal saturates per step
// (the sensor's output clips before it is averaged) and the sample clips again after noise.
#pragma once

#include <array>
#include <cstdint>

#include "spheres/hal/types.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/plant/hardware_model.hpp"
#include "spheres/plant/random.hpp"
#include "spheres/plant/world.hpp"

namespace spheres::plant {

/// Noise-free specific force along each accelerometer axis (the formula above), lever arms from
/// the vehicle file's centre of mass.
std::array<double, 3> specific_force(const VehicleModel& v, const BodyState& s, const Vec3& gravity);
/// The same with lever arms from `center_of_mass` (body frame, from the geometric centre).
std::array<double, 3> specific_force(const VehicleModel& v, const BodyState& s, const Vec3& gravity,
                                     const Vec3& center_of_mass);

class ImuModel {
 public:
  /// `hardware` gives the noise, bias and bias-walk figures (the sample rate is the plant's).
  ImuModel(const VehicleModel& vehicle, const HardwareModel& hardware, RandomStream rng);
  /// The state the first step starts from (the world's initial state).
  void start(const BodyState& s);
  /// Adds the 1 ms step that just ended: `s` is the world's state at its end (its accelerations
  /// are the step's means, its center_of_mass the current one). Never allocates.
  void accumulate(const BodyState& s, const Vec3& gravity);
  /// Adds a quiet stretch of the world (world.hpp: free flight, no force, zero g) in one go: the
  /// specific force's integral is Δω × r + (S − tr(S) I) r along each axis, with S = ∫ωωᵀ dt
  /// (ω × (ω × r) = (ωωᵀ − ωᵀω I) r), the gyros' that of ω. The plant lets a stretch start only
  /// while no gyro's signal is near its range, so none clips inside it.
  void accumulate(const QuietStretch& q);
  /// One sample at time t_us: the means over the steps accumulated since the previous sample, plus
  /// bias and noise; starts the next period. dt is the time since the previous sample (for the
  /// bias random walk). A sample with no step accumulated repeats the previous period's means.
  hal::ImuSample sample(hal::Micros t_us, double dt);

  int accumulated_steps() const { return steps_; }
  const std::array<double, 3>& accel_bias() const { return accel_bias_; }
  const std::array<double, 3>& gyro_bias() const { return gyro_bias_; }

 private:
  const VehicleModel& vehicle_;
  HardwareModel hardware_;
  RandomStream rng_;
  std::array<double, 3> accel_bias_{};
  std::array<double, 3> gyro_bias_{};
  // The period being integrated.
  std::array<double, 3> force_sum_{};
  std::array<double, 3> rate_sum_{};
  std::uint8_t saturated_ = 0;
  int steps_ = 0;
  std::array<double, 3> force_mean_{};  // the last period's means (for an empty period)
  std::array<double, 3> rate_mean_{};
  // The end of the previous step (the start of the next).
  bool started_ = false;
  Quaternion prev_attitude_;
  Vec3 prev_rate_ = Vec3::Zero();
};

}  // namespace spheres::plant
