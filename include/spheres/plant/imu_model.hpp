// The PADS local element (Section 3.2.1): three single-axis accelerometers, parallel to the body
// axes but off-centre, and three rate gyros. An accelerometer at r (body, from the centre of mass)
// senses the specific force
//   f = Θ(q) (a_cm − g) + ω̇ × r + ω × (ω × r)
// along its axis, plus bias, bias random walk and white noise. Gyros sense ω along their axes,
// saturating at ±gyro_range. On the lab table a_cm has no vertical part, so f shows the table's
// reaction, +g upward.
#pragma once

#include <array>

#include "spheres/hal/types.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/plant/random.hpp"
#include "spheres/plant/world.hpp"

namespace spheres::plant {

/// Noise-free specific force along each accelerometer axis (the formula above).
std::array<double, 3> specific_force(const VehicleModel& v, const BodyState& s, const Vec3& gravity);

class ImuModel {
 public:
  ImuModel(const VehicleModel& vehicle, RandomStream rng);
  /// One sample at time t_us from the truth state. dt is the time since the previous sample (for
  /// the bias random walk).
  hal::ImuSample sample(hal::Micros t_us, const BodyState& s, const Vec3& gravity, double dt);
  const std::array<double, 3>& accel_bias() const { return accel_bias_; }
  const std::array<double, 3>& gyro_bias() const { return gyro_bias_; }

 private:
  const VehicleModel& vehicle_;
  RandomStream rng_;
  std::array<double, 3> accel_bias_{};
  std::array<double, 3> gyro_bias_{};
};

}  // namespace spheres::plant
