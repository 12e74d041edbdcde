#include "spheres/plant/imu_model.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace spheres::plant {

std::array<double, 3> specific_force(const VehicleModel& v, const BodyState& s, const Vec3& gravity,
                                     const Vec3& center_of_mass) {
  const Vec3 f_cm = theta(s.attitude) * (s.com_acceleration - gravity);
  const Vec3& w = s.rate;
  const Vec3& wdot = s.angular_acceleration;
  std::array<double, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) {
    const InertialSensor& a = v.imu.accelerometers[i];
    const Vec3 r = a.position - center_of_mass;  // lever arm from the centre of mass (3.2.1)
    out[i] = a.axis.dot(f_cm + wdot.cross(r) + w.cross(w.cross(r)));
  }
  return out;
}

std::array<double, 3> specific_force(const VehicleModel& v, const BodyState& s, const Vec3& gravity) {
  return specific_force(v, s, gravity, v.center_of_mass);
}

ImuModel::ImuModel(const VehicleModel& vehicle, const HardwareModel& hardware, RandomStream rng)
    : vehicle_(vehicle), hardware_(hardware), rng_(rng) {
  const HardwareModel& h = hardware_;
  for (std::size_t i = 0; i < 3; ++i) {  // turn-on biases, fixed for the run
    accel_bias_[i] = rng_.normal(h.accel_bias);
    gyro_bias_[i] = rng_.normal(h.gyro_bias);
  }
}

void ImuModel::start(const BodyState& s) {
  prev_attitude_ = s.attitude;
  prev_rate_ = s.rate;
  started_ = true;
}

void ImuModel::accumulate(const BodyState& s, const Vec3& gravity) {
  if (!started_) start(s);
  // The step's midpoint: mean rate of a rate that changes linearly over the step, and the attitude
  // half-way (for unit quaternions on the same hemisphere the normalised sum is the geodesic
  // midpoint).
  BodyState mid = s;
  mid.rate = 0.5 * (prev_rate_ + s.rate);
  const double hemisphere = prev_attitude_.v.dot(s.attitude.v) < 0.0 ? -1.0 : 1.0;
  mid.attitude = normalized(Quaternion(prev_attitude_.v + hemisphere * s.attitude.v));
  const std::array<double, 3> f = specific_force(vehicle_, mid, gravity, s.center_of_mass);
  const double range = vehicle_.imu.gyro_range;
  for (std::size_t i = 0; i < 3; ++i) {
    force_sum_[i] += f[i];
    // The gyro's signal (rate + bias) clips before it is averaged.
    const double g = vehicle_.imu.gyros[i].axis.dot(mid.rate) + gyro_bias_[i];
    if (std::fabs(g) > range) saturated_ = static_cast<std::uint8_t>(saturated_ | (1U << i));
    rate_sum_[i] += std::clamp(g, -range, range) - gyro_bias_[i];
  }
  ++steps_;
  prev_attitude_ = s.attitude;
  prev_rate_ = s.rate;
}

void ImuModel::accumulate(const QuietStretch& q) {
  if (q.steps <= 0) return;
  // The per-step sums hold each step's mean: a stretch of n steps adds n times its mean.
  const double per_step = static_cast<double>(q.steps) / q.seconds;
  const Mat3 centripetal = q.rate_outer_integral - q.rate_outer_integral.trace() * Mat3::Identity();
  for (std::size_t i = 0; i < 3; ++i) {
    const InertialSensor& a = vehicle_.imu.accelerometers[i];
    const Vec3 r = a.position - q.center_of_mass;
    // Θ(a − g) + ω̇ × r + ω × (ω × r) integrated: the thrust's body-fixed specific force (powered
    // stretches), Δω × r, and (∫ωωᵀ − tr(∫ωωᵀ) I) r.
    if (q.specific_force_integral.squaredNorm() > 0.0)
      force_sum_[i] += per_step * a.axis.dot(q.specific_force_integral + q.rate_change.cross(r) + centripetal * r);
    else
      force_sum_[i] += per_step * a.axis.dot(q.rate_change.cross(r) + centripetal * r);
    rate_sum_[i] += per_step * vehicle_.imu.gyros[i].axis.dot(q.rate_integral);
  }
  steps_ += q.steps;
  prev_attitude_ = q.end_attitude;
  prev_rate_ = q.end_rate;
  started_ = true;
}

hal::ImuSample ImuModel::sample(hal::Micros t_us, double dt) {
  const HardwareModel& h = hardware_;
  const double walk = std::sqrt(std::max(dt, 0.0));
  if (steps_ > 0) {
    const double n = static_cast<double>(steps_);
    for (std::size_t i = 0; i < 3; ++i) {
      force_mean_[i] = force_sum_[i] / n;
      rate_mean_[i] = rate_sum_[i] / n;
    }
  }
  hal::ImuSample out;
  out.t_us = t_us;
  out.gyro_saturated = saturated_;
  const double range = vehicle_.imu.gyro_range;
  // The sample's 12 normals, in the order the loop below uses them, from a local copy of the
  // stream: its state stays in registers instead of going back to the member after each draw.
  std::array<double, 12> z;
  RandomStream rng = rng_;
  for (double& x : z) x = rng.normal();
  rng_ = rng;
  for (std::size_t i = 0; i < 3; ++i) {
    accel_bias_[i] += h.accel_bias_walk * walk * z[4 * i];
    gyro_bias_[i] += h.gyro_bias_walk * walk * z[4 * i + 1];
    out.accel[i] = force_mean_[i] + accel_bias_[i] + h.accel_noise * z[4 * i + 2];
    const double g = rate_mean_[i] + gyro_bias_[i] + h.gyro_noise * z[4 * i + 3];
    if (std::fabs(g) > range) out.gyro_saturated = static_cast<std::uint8_t>(out.gyro_saturated | (1U << i));
    out.gyro[i] = std::clamp(g, -range, range);
  }
  force_sum_.fill(0.0);
  rate_sum_.fill(0.0);
  saturated_ = 0;
  steps_ = 0;
  return out;
}

}  // namespace spheres::plant
