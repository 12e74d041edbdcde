#include "spheres/plant/imu_model.hpp"

#include <algorithm>
#include <cmath>

namespace spheres::plant {

std::array<double, 3> specific_force(const VehicleModel& v, const BodyState& s, const Vec3& gravity) {
  const Vec3 f_cm = theta(s.attitude) * (s.com_acceleration - gravity);
  const Vec3& w = s.rate;
  const Vec3& wdot = s.angular_acceleration;
  std::array<double, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) {
    const InertialSensor& a = v.imu.accelerometers[i];
    const Vec3 r = a.position - v.center_of_mass;  // lever arm from the centre of mass (3.2.1)
    out[i] = a.axis.dot(f_cm + wdot.cross(r) + w.cross(w.cross(r)));
  }
  return out;
}

ImuModel::ImuModel(const VehicleModel& vehicle, RandomStream rng) : vehicle_(vehicle), rng_(rng) {
  const HardwareModel& h = vehicle.hardware;
  for (std::size_t i = 0; i < 3; ++i) {  // turn-on biases, fixed for the run
    accel_bias_[i] = rng_.normal(h.accel_bias);
    gyro_bias_[i] = rng_.normal(h.gyro_bias);
  }
}

hal::ImuSample ImuModel::sample(hal::Micros t_us, const BodyState& s, const Vec3& gravity, double dt) {
  const HardwareModel& h = vehicle_.hardware;
  const double walk = std::sqrt(std::max(dt, 0.0));
  hal::ImuSample out;
  out.t_us = t_us;
  const std::array<double, 3> f = specific_force(vehicle_, s, gravity);
  for (std::size_t i = 0; i < 3; ++i) {
    accel_bias_[i] += rng_.normal(h.accel_bias_walk * walk);
    gyro_bias_[i] += rng_.normal(h.gyro_bias_walk * walk);
    out.accel[i] = f[i] + accel_bias_[i] + rng_.normal(h.accel_noise);
    const double g = vehicle_.imu.gyros[i].axis.dot(s.rate) + gyro_bias_[i] + rng_.normal(h.gyro_noise);
    const double range = vehicle_.imu.gyro_range;
    if (std::fabs(g) > range) out.gyro_saturated = static_cast<std::uint8_t>(out.gyro_saturated | (1U << i));
    out.gyro[i] = std::clamp(g, -range, range);
  }
  return out;
}

}  // namespace spheres::plant
