#include "imu_track.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "spheres/estimation/propagation.hpp"

namespace spheres::calibration {
namespace {

Mat3 exp_so3(const Vec3& w) {
  const double a = w.norm();
  if (a < 1e-14) return Mat3::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

ImuTrack::ImuTrack(const VehicleModel& vehicle, const std::vector<hal::ImuSample>& samples) {
  const estimation::LeverArm arm(vehicle);
  std::vector<const hal::ImuSample*> kept;
  for (const hal::ImuSample& s : samples)
    if (kept.empty() || s.t_us > kept.back()->t_us) kept.push_back(&s);
  for (const hal::ImuSample* s : kept) {
    t_us_.push_back(s->t_us);
    rate_.push_back(arm.body_rate(s->gyro, Vec3::Zero()));
  }
  if (t_us_.size() > 1) first_period_us_ = t_us_[1] - t_us_[0];
  // ω̇ for the lever-arm term of 3.2.1 from rates smoothed over kSmooth samples: a plain difference
  // of two noisy samples would put √2 σ_ω |p| / dt into every specific force (~0.04 m/s² here).
  const std::size_t n = t_us_.size();
  std::vector<Vec3> smooth(n, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i >= kSmooth / 2 ? i - kSmooth / 2 : 0, hi = std::min(n - 1, i + kSmooth / 2);
    for (std::size_t k = lo; k <= hi; ++k) smooth[i] += rate_[k];
    smooth[i] /= static_cast<double>(hi - lo + 1);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = i > 0 ? 1e-6 * static_cast<double>(t_us_[i] - t_us_[i - 1]) : 0.0;
    const Vec3 wdot = dt > 0.0 ? Vec3((smooth[i] - smooth[i - 1]) / dt) : Vec3::Zero();
    force_.push_back(arm.origin_specific_force(kept[i]->accel, Vec3::Zero(), rate_[i], wdot));
  }
  for (const InertialSensor& a : vehicle.imu.accelerometers) lever_ = std::max(lever_, a.position.norm());
}

void ImuTrack::integrate(hal::Micros t_a, const std::vector<hal::Micros>& times, std::vector<Preintegrated>& out) const {
  Preintegrated acc;
  if (t_us_.empty()) {
    for (hal::Micros t : times) {
      acc.seconds = 1e-6 * static_cast<double>(t - t_a);
      out.push_back(acc);
    }
    return;
  }
  // The sample whose period contains t_a: the first with t_us_ >= t_a.
  std::size_t i = static_cast<std::size_t>(std::lower_bound(t_us_.begin(), t_us_.end(), t_a) - t_us_.begin());
  hal::Micros now = t_a;
  auto sample_start = [&](std::size_t k) { return k == 0 ? t_us_[0] - first_period_us_ : t_us_[k - 1]; };
  // A cut at `t` through sample k: how its Δv splits is unknown, |f|·min(part before, part after).
  auto cut_variance = [&](std::size_t k, hal::Micros t) {
    if (k >= t_us_.size()) return 0.0;
    const double period = 1e-6 * static_cast<double>(t_us_[k] - sample_start(k));
    const double before = 1e-6 * static_cast<double>(t - sample_start(k));
    if (!(before > 0.0 && before < period)) return 0.0;
    const double s = force_[k].norm() * std::min(before, period - before);
    return s * s;
  };
  const double split_var = cut_variance(i, t_a);  // the part of sample i before t_a is not ours
  for (hal::Micros t : times) {
    while (now < t) {
      const std::size_t k = std::min(i, t_us_.size() - 1);
      const hal::Micros seg_end = i < t_us_.size() ? std::min(t, t_us_[i]) : t;
      const double dt = 1e-6 * static_cast<double>(seg_end - now);
      const Mat3 mid = acc.rotation * exp_so3(rate_[k] * (0.5 * dt));
      const Vec3 dv = mid * force_[k] * dt;
      acc.position += acc.velocity * dt + 0.5 * dv * dt;
      acc.velocity += dv;
      acc.rotation = acc.rotation * exp_so3(rate_[k] * dt);
      now = seg_end;
      if (i < t_us_.size() && now >= t_us_[i]) ++i;
    }
    Preintegrated q = acc;
    q.seconds = 1e-6 * static_cast<double>(t - t_a);
    q.split_sigma = std::sqrt(split_var + cut_variance(i, t));  // and the part of sample i after t
    out.push_back(q);
  }
}

}  // namespace spheres::calibration
