#include "spheres/estimation/propagation.hpp"

#include <algorithm>
#include <cmath>

namespace spheres::estimation {
namespace {

constexpr double kStandardGravity = 9.80665;  // [m/s²]

Snapshot extrapolate(const Snapshot& s, hal::Micros t_us) {
  const double dt = static_cast<double>(t_us - s.t_us) * 1e-6;
  Snapshot out = s;
  out.t_us = t_us;
  out.position = s.position + s.velocity * dt;
  out.attitude = normalized(propagate(s.attitude, s.rate, dt));
  return out;
}

bool finite(const std::array<double, 3>& a) {
  return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}

Mat3 inverse_or_identity(const Mat3& m) {
  const double d = m.determinant();
  if (!std::isfinite(d) || std::fabs(d) < 1e-9) return Mat3::Identity();
  return m.inverse();
}

}  // namespace

// --- StateHistory -------------------------------------------------------------------------------

void StateHistory::clear() {
  head_ = 0;
  count_ = 0;
  pending_ = false;
  dr_.setZero();
  dv_.setZero();
  dg_ = Quaternion::identity();
}

void StateHistory::push(const Snapshot& s) {
  if (pending_) commit();
  ring_[static_cast<std::size_t>(head_)] = s;
  head_ = (head_ + 1) % kSize;
  if (count_ < kSize) ++count_;
}

Snapshot StateHistory::raw(int i) const {
  return ring_[static_cast<std::size_t>((head_ - count_ + i + 2 * kSize) % kSize)];
}

Snapshot StateHistory::corrected(const Snapshot& s) const {
  if (!pending_) return s;
  Snapshot out = s;
  out.position = s.position + dr_ - dv_ * (static_cast<double>(t_ref_us_ - s.t_us) * 1e-6);
  out.velocity = s.velocity + dv_;
  out.attitude = normalized(compose(s.attitude, dg_));
  return out;
}

Snapshot StateHistory::newest() const {
  if (count_ == 0) return Snapshot{};
  return corrected(raw(count_ - 1));
}

Snapshot StateHistory::at(hal::Micros t_us) const {
  if (count_ == 0) {
    Snapshot s;
    s.t_us = t_us;
    return s;
  }
  const Snapshot last = raw(count_ - 1);
  if (t_us >= last.t_us) return corrected(extrapolate(last, t_us));
  const Snapshot first = raw(0);
  if (t_us <= first.t_us) return corrected(extrapolate(first, t_us));
  for (int i = count_ - 2; i >= 0; --i) {
    const Snapshot a = raw(i);
    if (a.t_us > t_us) continue;
    const Snapshot b = raw(i + 1);
    const double span = static_cast<double>(b.t_us - a.t_us);
    const double w = span > 0.0 ? static_cast<double>(t_us - a.t_us) / span : 0.0;
    Snapshot s;
    s.t_us = t_us;
    s.position = (1.0 - w) * a.position + w * b.position;
    s.velocity = (1.0 - w) * a.velocity + w * b.velocity;
    s.rate = (1.0 - w) * a.rate + w * b.rate;
    const double sign = a.attitude.v.dot(b.attitude.v) < 0.0 ? -1.0 : 1.0;
    s.attitude = normalized(Quaternion((1.0 - w) * a.attitude.v + w * sign * b.attitude.v));
    return corrected(s);
  }
  return corrected(first);
}

void StateHistory::correct(const Vec3& dr, const Vec3& dv, const Quaternion& dg, hal::Micros t_ref_us) {
  if (pending_ && t_ref_us != t_ref_us_) commit();
  if (!pending_) {
    pending_ = true;
    t_ref_us_ = t_ref_us;
    dr_.setZero();
    dv_.setZero();
    dg_ = Quaternion::identity();
  }
  dr_ += dr;
  dv_ += dv;
  dg_ = normalized(compose(dg_, dg));
}

void StateHistory::commit() {
  if (!pending_) return;
  for (int i = 0; i < count_; ++i) {
    const auto slot = static_cast<std::size_t>((head_ - count_ + i + 2 * kSize) % kSize);
    ring_[slot] = corrected(ring_[slot]);
  }
  pending_ = false;
}

// --- LeverArm -----------------------------------------------------------------------------------

LeverArm::LeverArm(const VehicleModel& v) {
  Mat3 a, g;
  for (std::size_t i = 0; i < 3; ++i) {
    pos_[i] = v.imu.accelerometers[i].position;
    axis_[i] = v.imu.accelerometers[i].axis.normalized();
    a.row(static_cast<Eigen::Index>(i)) = axis_[i].transpose();
    g.row(static_cast<Eigen::Index>(i)) = v.imu.gyros[i].axis.normalized().transpose();
  }
  accel_inv_ = inverse_or_identity(a);
  gyro_inv_ = inverse_or_identity(g);
}

Vec3 LeverArm::origin_specific_force(const std::array<double, 3>& accel, const Vec3& bias, const Vec3& w,
                                     const Vec3& wdot) const {
  Vec3 without_wdot;
  return origin_specific_force(accel, bias, w, wdot, without_wdot);
}

Vec3 LeverArm::origin_specific_force(const std::array<double, 3>& accel, const Vec3& bias, const Vec3& w,
                                     const Vec3& wdot, Vec3& without_wdot) const {
  Vec3 y, y0;
  for (std::size_t i = 0; i < 3; ++i) {
    const Vec3& p = pos_[i];
    // 3.2.1: the accelerometer at p senses f₀ + ω̇ × p + ω × (ω × p) along its axis.
    const Vec3 centripetal = w.cross(w.cross(p));
    y[static_cast<Eigen::Index>(i)] = accel[i] - axis_[i].dot(wdot.cross(p) + centripetal);
    y0[static_cast<Eigen::Index>(i)] = accel[i] - axis_[i].dot(centripetal);  // (0 × p + c is c exactly)
  }
  without_wdot = accel_inv_ * y0 - bias;
  return accel_inv_ * y - bias;
}

Vec3 LeverArm::body_rate(const std::array<double, 3>& gyro, const Vec3& bias) const {
  return gyro_inv_ * Vec3(gyro[0], gyro[1], gyro[2]) - bias;
}

Vec3 testbed_gravity(const Testbed& tb) {
  if (tb.gravity != GravityMode::Lab) return Vec3::Zero();
  // The table plane is the global x–y plane; its documented slope tilts the vertical.
  return Vec3(-kStandardGravity * std::sin(tb.table.tilt.x()), -kStandardGravity * std::sin(tb.table.tilt.y()),
              -kStandardGravity);
}

// --- InertialPropagator -------------------------------------------------------------------------

InertialPropagator::InertialPropagator(const VehicleModel& v, const Testbed& tb)
    : lever_(v), gravity_(testbed_gravity(tb)), planar_(tb.gravity == GravityMode::Lab) {
  for (std::size_t i = 0; i < 3; ++i) gyro_axis_[i] = v.imu.gyros[i].axis.normalized();
  gyro_range_ = v.imu.gyro_range;
  for (const InertialSensor& a : v.imu.accelerometers) lever_max_ = std::max(lever_max_, a.position.norm());
  // J about the centre of mass (Eq. 3.44); on the lab table the air carriage turns with the sphere.
  inertia_ = v.inertia;
  if (planar_) inertia_(2, 2) += tb.table.carriage_inertia_z;
  inertia_inv_ = inverse_or_identity(inertia_);
  // What the thrusters can do about each body axis: every thruster whose moment (p − c) × d has a
  // component of that sign, fully on (Section 2.3's couples; the mixer never exceeds it).
  for (const Thruster& th : v.thrusters) {
    const Vec3 m = (th.position - v.center_of_mass).cross(th.direction) * v.thrust;
    torque_max_ += m.cwiseMax(0.0);
    torque_min_ += m.cwiseMin(0.0);
  }
  for (int i = 0; i < 3; ++i) {
    const double m = std::max(torque_max_[i], -torque_min_[i]);
    max_angular_acceleration_ = std::max(max_angular_acceleration_, (inertia_inv_.col(i) * m).norm());
  }
  reset(State{}, 0);
}

void InertialPropagator::set_torque(const Vec3& torque_body) {
  torque_known_ = true;
  if (!torque_body.allFinite()) {
    torque_.setZero();
    return;
  }
  torque_ = torque_body.cwiseMin(torque_max_).cwiseMax(torque_min_);
}

Vec3 InertialPropagator::euler_acceleration(const Vec3& w) const {
  // Eq. 3.47: ω̇ = J⁻¹ R(ω) + J⁻¹ m, R(ω) = −[ω×] J ω (Eqs. 3.45–3.46).
  return inertia_inv_ * (torque_ - w.cross(inertia_ * w));
}

Vec3 InertialPropagator::modelled_rate(const std::array<double, 3>& gyro, const Vec3& gyro_bias, std::uint8_t sat,
                                       double dt, Mat3& modelled) const {
  // Euler's equations from the previous rate, midpoint rule in steps of at most 10 ms.
  Vec3 w = last_rate_;
  const int n = std::max(1, static_cast<int>(std::ceil(dt / 0.01)));
  const double h = dt / n;
  for (int k = 0; k < n; ++k) {
    const Vec3 mid = w + 0.5 * h * euler_acceleration(w);
    w += h * euler_acceleration(mid);
  }
  if (planar_) w.head<2>().setZero();
  // Gyro i reads a_iᵀ(ω + b) (b the body-frame bias, LeverArm::body_rate). The unsaturated ones are
  // constraints on ω; keep the modelled rate's component outside their span (Gram–Schmidt basis e_k
  // of the constraint rows with values c_k = e_kᵀω).
  std::array<Vec3, 3> e;
  std::array<double, 3> c{};
  int count = 0;
  auto constrain = [&](const Vec3& a, double value) {
    Vec3 r = a;
    double val = value;
    for (int k = 0; k < count; ++k) {
      const auto ks = static_cast<std::size_t>(k);
      const double d = a.dot(e[ks]);
      r -= d * e[ks];
      val -= d * c[ks];
    }
    const double norm = r.norm();
    if (count >= 3 || norm < 1e-6) return;
    e[static_cast<std::size_t>(count)] = r / norm;
    c[static_cast<std::size_t>(count)] = val / norm;
    ++count;
  };
  auto solve = [&]() {
    Vec3 out = w;
    for (int k = 0; k < count; ++k) {
      const auto ks = static_cast<std::size_t>(k);
      out += (c[ks] - e[ks].dot(w)) * e[ks];
    }
    return out;
  };
  for (std::size_t i = 0; i < 3; ++i)
    if (!((sat >> i) & 1U)) constrain(gyro_axis_[i], gyro[i] - gyro_axis_[i].dot(gyro_bias));
  if (planar_) {  // on the table the rate is about z only
    constrain(Vec3::UnitX(), 0.0);
    constrain(Vec3::UnitY(), 0.0);
  }
  modelled = Mat3::Identity();
  for (int k = 0; k < count; ++k) modelled -= e[static_cast<std::size_t>(k)] * e[static_cast<std::size_t>(k)].transpose();
  Vec3 out = solve();
  // A saturated gyro's truth is beyond its range, on the side of its reading.
  for (std::size_t i = 0; i < 3; ++i) {
    if (!((sat >> i) & 1U)) continue;
    const double sign = gyro[i] < 0.0 ? -1.0 : 1.0;
    const double bound = sign * gyro_range_ - gyro_axis_[i].dot(gyro_bias);
    if (sign * gyro_axis_[i].dot(out) < sign * bound) {
      constrain(gyro_axis_[i], bound);
      out = solve();
    }
  }
  return out;
}

void InertialPropagator::constrain(State& s) const {
  if (!planar_) return;
  s.attitude = normalized(Quaternion(0.0, 0.0, s.attitude.q3(), s.attitude.q4()));
  s.rate.x() = 0.0;
  s.rate.y() = 0.0;
  s.velocity.z() = 0.0;
}

void InertialPropagator::reset(const State& s, hal::Micros t_us) {
  state_ = s;
  state_.attitude = normalized(s.attitude);
  if (!all_finite_state()) state_ = State{};
  constrain(state_);
  t_us_ = t_us;
  hold_ = false;
  have_sample_ = false;
  saturated_ = 0;
  rate_sigma_ = 0.0;
  last_rate_ = state_.rate;
  last_accel_.setZero();
  history_.clear();
  history_.push(Snapshot{t_us_, state_.position, state_.velocity, state_.attitude, state_.rate});
}

bool InertialPropagator::all_finite_state() const {
  return state_.position.allFinite() && state_.velocity.allFinite() && state_.attitude.v.allFinite() &&
         state_.rate.allFinite();
}

InertialPropagator::Step InertialPropagator::propagate(const hal::ImuSample& imu, const Vec3& gyro_bias,
                                                       const Vec3& accel_bias) {
  Step st;
  if (!finite(imu.accel) || !finite(imu.gyro) || imu.t_us <= t_us_) return st;
  const double dt = static_cast<double>(imu.t_us - t_us_) * 1e-6;
  // Saturated gyros: the plant's flags, or a reading at the range (hardware that sets no flag).
  std::uint8_t sat = static_cast<std::uint8_t>(imu.gyro_saturated & 0x7U);
  for (std::size_t i = 0; i < 3; ++i)
    if (gyro_range_ > 0.0 && std::fabs(imu.gyro[i]) >= gyro_range_) sat = static_cast<std::uint8_t>(sat | (1U << i));
  Mat3 modelled = Mat3::Zero();
  Vec3 w;
  double wdot_sigma = 0.0;
  if (sat != 0) {
    w = modelled_rate(imu.gyro, gyro_bias, sat, dt, modelled);
    // The modelled rate's 1σ: known at the onset (the rate had just reached the range), then
    // growing with the torque's relative error and the unmodelled angular acceleration.
    if (saturated_ == 0) rate_sigma_ = noise_.rate_sigma0;
    wdot_sigma = torque_known_ ? noise_.torque_sigma * (inertia_inv_ * torque_).norm() + noise_.accel_sigma
                               : max_angular_acceleration_;
    rate_sigma_ += wdot_sigma * dt;
  } else {
    w = lever_.body_rate(imu.gyro, gyro_bias);
    rate_sigma_ = 0.0;
  }
  if (planar_) w.head<2>().setZero();
  // ω̇ from successive gyro samples (3.2.1); not across a gap, where it would be meaningless. While
  // a gyro is saturated, and on the sample after (the measured rate replaces the modelled one with a
  // step), Euler's equations give it.
  const bool differenced = have_sample_ && dt <= kMaxDifferenceInterval;
  Vec3 wdot = differenced ? Vec3((w - last_rate_) / dt) : Vec3::Zero();
  if (sat != 0 || saturated_ != 0) wdot = euler_acceleration(w);
  if (planar_) wdot.head<2>().setZero();
  saturated_ = sat;
  Vec3 f_plain;  // the specific force without the ω̇ term: the thrust indicator's, below
  const Vec3 f = lever_.origin_specific_force(imu.accel, accel_bias, w, wdot, f_plain);
  // Each sample is the mean over its sample period (integrate-and-dump, as the plant's IMU): the
  // measured rate is the interval's mean rate, the specific force its mean. A modelled rate is the
  // model's value at the sample: the interval's mean is the average with the previous one.
  const Vec3 w_mean = sat != 0 && have_sample_ ? Vec3(0.5 * (w + last_rate_)) : w;

  // Quaternion: q̇ = ½ Ω(ω) q (Eq. 3.50, 3.54), exact for the interval's mean rate. Acceleration of
  // the origin, global: Θᵀ f + g (Eq. 3.48 with the measured specific force), the interval's mean
  // specific force turned with the attitude at mid-interval. Both attitudes are spheres::propagate
  // of the same q and ω, sharing its Ω(ω) q.
  const Vec4 wq = omega_matrix(w_mean) * state_.attitude.v;
  const double rate = w_mean.norm();
  const RotationCoefficients whole = rotation_coefficients(rate, dt), mid = rotation_coefficients(rate, 0.5 * dt);
  const Quaternion q = normalized(Quaternion(whole.c * state_.attitude.v + whole.s * wq));
  const Quaternion q_mid = normalized(Quaternion(mid.c * state_.attitude.v + mid.s * wq));
  Vec3 a = theta(q_mid).transpose() * f + gravity_;
  if (planar_) a.z() = 0.0;
  const Vec3 a_mean = a;
  // ṙ = v, v̇ = a (Eqs. 3.52–3.55) over the interval at its mean acceleration.
  state_.position += state_.velocity * dt + 0.5 * a_mean * dt * dt;
  state_.velocity += a_mean * dt;
  if (hold_) {
    state_.position = hold_position_;
    state_.velocity.setZero();
  }
  state_.attitude = q;
  state_.rate = w;
  constrain(state_);

  const bool have_previous = have_sample_;
  const Vec3 previous_accel = last_accel_;
  last_rate_ = w;
  last_accel_ = a;
  have_sample_ = true;
  t_us_ = imu.t_us;
  history_.push(Snapshot{t_us_, state_.position, state_.velocity, state_.attitude, state_.rate});

  st.ok = true;
  st.dt = dt;
  st.rate = w;
  st.mean_rate = w_mean;
  st.f_body = f;
  st.accel = a_mean;
  st.accel_change = have_previous ? Vec3(a - previous_accel) : Vec3::Zero();
  Vec3 a_plain = theta(q).transpose() * f_plain + gravity_;
  if (planar_) a_plain.z() = 0.0;
  st.thrust_indicator = a_plain.norm();
  st.saturated = sat;
  st.modelled = modelled;
  st.rate_sigma = rate_sigma_;
  if (sat != 0) st.specific_force_sigma = lever_max_ * (2.0 * w.norm() * rate_sigma_ + wdot_sigma);
  return st;
}

void InertialPropagator::hold(const Vec3& position) {
  hold_ = true;
  hold_position_ = position;
  apply_correction(position - state_.position, -state_.velocity, state_.attitude);
}

void InertialPropagator::apply_correction(const Vec3& dr, const Vec3& dv, const Quaternion& q_new) {
  const Quaternion qn = normalized(q_new);
  history_.correct(dr, dv, global_correction(state_.attitude, qn), t_us_);
  state_.position += dr;
  state_.velocity += dv;
  state_.attitude = qn;
  constrain(state_);
}

void propagate_pv_covariance(Mat6& P, double dt, double q_r, double q_v) {
  // Φ = exp(F dt) with F of Eq. 3.58; Q_d = ∫₀^dt Φ(s) Q Φ(s)ᵀ ds (Eq. 3.36 integrated exactly).
  const Mat3 Prr = P.topLeftCorner<3, 3>(), Prv = P.topRightCorner<3, 3>(), Pvv = P.bottomRightCorner<3, 3>();
  const Mat3 I = Mat3::Identity();
  const Mat3 nrr = Prr + dt * (Prv + Prv.transpose()) + dt * dt * Pvv + (q_r * dt + q_v * dt * dt * dt / 3.0) * I;
  const Mat3 nrv = Prv + dt * Pvv + (q_v * dt * dt / 2.0) * I;
  const Mat3 nvv = Pvv + (q_v * dt) * I;
  P.topLeftCorner<3, 3>() = 0.5 * (nrr + nrr.transpose());
  P.topRightCorner<3, 3>() = nrv;
  P.bottomLeftCorner<3, 3>() = nrv.transpose();
  P.bottomRightCorner<3, 3>() = 0.5 * (nvv + nvv.transpose());
}

}  // namespace spheres::estimation
