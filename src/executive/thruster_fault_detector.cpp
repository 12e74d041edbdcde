#include "spheres/executive/thruster_fault_detector.hpp"

#include <cmath>
#include <cstdlib>

#include "spheres/gnc/thruster_mixing.hpp"

namespace spheres::exec {
namespace {
// How far the residual along a thruster may be from what its failure predicts (+1 stuck open,
// −duty stuck closed), in units of the thruster's wrench.
constexpr double kHypothesisTolerance = 0.4;
}  // namespace

const char* thruster_fault_name(ThrusterFaultKind k) {
  return k == ThrusterFaultKind::StuckOpen ? "stuck open" : "stuck closed";
}

ThrusterFaultDetector::ThrusterFaultDetector(const VehicleModel& v, const FaultDetectorConfig& config)
    : config_(config),
      wrench_(gnc::effectiveness(v, v.thrust, v.center_of_mass)),
      inertia_(v.inertia),
      mass_(v.mass + config.extra_mass) {
  inertia_(2, 2) += config.extra_inertia_z;
  // One thruster's force and the largest torque one thruster gives set the units.
  double t0 = 0.0;
  for (int j = 0; j < kThrusterCount; ++j) t0 = std::max(t0, wrench_.col(j).tail<3>().norm());
  scale_ << Vec3::Constant(1.0 / v.thrust), Vec3::Constant(1.0 / t0);
  if (config_.planar) scale_[2] = scale_[3] = scale_[4] = 0.0;  // the glass carries z force, x/y torque
  for (std::size_t i = 0; i < 3; ++i) {
    accel_axis_[i] = v.imu.accelerometers[i].axis;
    accel_offset_[i] = v.imu.accelerometers[i].position - v.center_of_mass;
  }
}

void ThrusterFaultDetector::add_imu(const hal::ImuSample& s) {
  if (n_ == 0) first_us_ = s.t_us;
  last_us_ = s.t_us;
  if (n_ < static_cast<int>(samples_.size())) samples_[static_cast<std::size_t>(n_)] = s;
  ++n_;
  accel_sum_ += Vec3(s.accel[0], s.accel[1], s.accel[2]);
  rate_sum_ += Vec3(s.gyro[0], s.gyro[1], s.gyro[2]);
}

bool ThrusterFaultDetector::window_ready() const {
  if (n_ < 4) return false;
  // n samples span (n − 1) sample periods; the window is n periods.
  const double span = static_cast<double>(last_us_ - first_us_) * 1e-6;
  return span * static_cast<double>(n_) / static_cast<double>(n_ - 1) >= config_.window_s - 1e-9 ||
         n_ >= static_cast<int>(samples_.size());
}

std::optional<ThrusterFault> ThrusterFaultDetector::end_window(const std::array<double, kThrusterCount>& thrust_s) {
  if (n_ < 4) return fault_;
  const int n = std::min(n_, static_cast<int>(samples_.size()));
  const double window = static_cast<double>(last_us_ - first_us_) * 1e-6 * static_cast<double>(n_) / static_cast<double>(n_ - 1);
  // Rates: the mean, and the change between the halves' means (their centres window/2 apart).
  const Vec3 w = rate_sum_ / static_cast<double>(n_);
  Vec3 w1 = Vec3::Zero(), w2 = Vec3::Zero();
  const int half = n / 2;
  for (int k = 0; k < n; ++k) {
    const hal::ImuSample& s = samples_[static_cast<std::size_t>(k)];
    (k < half ? w1 : w2) += Vec3(s.gyro[0], s.gyro[1], s.gyro[2]);
  }
  w1 /= static_cast<double>(half);
  w2 /= static_cast<double>(n - half);
  const Vec3 alpha = (w2 - w1) / (0.5 * window);
  const Vec3 a_read = accel_sum_ / static_cast<double>(n_);
  Vec3 a = Vec3::Zero();
  for (std::size_t i = 0; i < 3; ++i) {
    const Vec3& r = accel_offset_[i];
    const double rotational = accel_axis_[i].dot(alpha.cross(r) + w.cross(w.cross(r)));
    a += accel_axis_[i] * (a_read[static_cast<Eigen::Index>(i)] - rotational);  // axes are the body axes
  }
  Eigen::Matrix<double, 6, 1> measured;
  measured << mass_ * a, inertia_ * alpha + w.cross(inertia_ * w);
  Eigen::Matrix<double, 6, 1> commanded = Eigen::Matrix<double, 6, 1>::Zero();
  for (int j = 0; j < kThrusterCount; ++j)
    commanded += wrench_.col(j) * (thrust_s[static_cast<std::size_t>(j)] / window);
  const Eigen::Matrix<double, 6, 1> raw = (measured - commanded).cwiseProduct(scale_);
  const Eigen::Matrix<double, 6, 1> residual = raw - bias_;

  n_ = 0;
  accel_sum_.setZero();
  rate_sum_.setZero();
  ++windows_;
  if (fault_) return fault_;

  // The thruster whose failure explains the residual best. A stuck-open thruster adds its whole
  // wrench (score +1, whatever was commanded); a stuck-closed one takes away what it was commanded
  // (score −duty). Back-to-back thrusters have opposite columns, so "j pushes uncommanded" and
  // "its partner, commanded, gives nothing" both fit the residual's direction: the magnitude
  // tells them apart (only a partner commanded full on is truly ambiguous: then stuck open wins,
  // the likelier failure of a valve).
  int best = 0;
  double best_score = 0.0, best_error = 1e300;
  for (int j = 0; j < kThrusterCount; ++j) {
    const Eigen::Matrix<double, 6, 1> col = wrench_.col(j).cwiseProduct(scale_);
    const double c2 = col.squaredNorm();
    const double score = c2 > 0.0 ? residual.dot(col) / c2 : 0.0;
    scores_[static_cast<std::size_t>(j)] = score;
    const double rest = c2 > 0.0 ? (residual - score * col).norm() / std::sqrt(c2) : 1e300;
    if (rest > config_.fit) continue;
    peak_ = std::max(peak_, std::fabs(score));
    const double duty = thrust_s[static_cast<std::size_t>(j)] / window;
    const double error = score > 0.0 ? std::fabs(score - 1.0) : std::fabs(-score - duty);
    if (std::fabs(score) < config_.threshold || error > kHypothesisTolerance) continue;
    const double key = error - (score > 0.0 ? 1e-6 : 0.0);
    if (key < best_error) {
      best = j + 1;
      best_score = score;
      best_error = key;
    }
  }
  const int candidate = best == 0 ? 0 : (best_score > 0.0 ? best : -best);
  if (candidate == 0) bias_ += (raw - bias_) * std::min(1.0, window / config_.bias_time_s);
  streak_ = candidate != 0 && candidate == candidate_ ? streak_ + 1 : (candidate != 0 ? 1 : 0);
  candidate_ = candidate;
  if (candidate != 0 && streak_ >= config_.persist_windows)
    fault_ = ThrusterFault{best, best_score > 0.0 ? ThrusterFaultKind::StuckOpen : ThrusterFaultKind::StuckClosed, last_us_,
                           std::fabs(best_score)};
  return fault_;
}

}  // namespace spheres::exec
