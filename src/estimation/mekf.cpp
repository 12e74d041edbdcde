#include "spheres/estimation/mekf.hpp"

#include "spheres/estimation/lost_estimate.hpp"

#include <algorithm>
#include <cmath>

#include "linalg.hpp"

namespace spheres::estimation {
namespace {

double standard_normal_quantile(double p) {
  double lo = -12.0, hi = 12.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

// δq for a small body-frame rotation δθ: Θ(δq) = I − [δθ×] to first order.
Quaternion small_rotation(const Vec3& dtheta) {
  const double angle = dtheta.norm();
  if (angle < 1e-12) return normalized(Quaternion(0.5 * dtheta.x(), 0.5 * dtheta.y(), 0.5 * dtheta.z(), 1.0));
  return from_axis_angle(dtheta / angle, angle);
}

}  // namespace

double chi2_quantile(double p, int dof) {
  const double k = std::max(1, dof);
  const double z = standard_normal_quantile(p);
  const double a = 2.0 / (9.0 * k);
  const double c = 1.0 - a + z * std::sqrt(a);  // Wilson–Hilferty
  return k * c * c * c;
}

namespace {

RangePrediction predict_range_b2g(const Vec3& r_m, const Mat3& b2g, const Vec3& sigma, const Vec3& t, double age) {
  RangePrediction out;
  const Vec3 lever = b2g * sigma;        // Θᵀ σ (Eq. 3.59)
  const Vec3 d = t - r_m - lever;        // v'_hij
  out.range = d.norm();                  // Eq. 3.60
  if (!(out.range > 1e-9)) return out;
  out.u = d / out.range;
  out.h.segment<3>(kPos) = -out.u.transpose();
  out.h.segment<3>(kVel) = age * out.u.transpose();
  const Vec3 att = (out.u.transpose() * b2g * skew(sigma)).transpose();  // uᵀ Θᵀ [σ×]
  out.h.segment<3>(kAtt) = att.transpose();
  out.h.segment<3>(kGyroBias) = age * att.transpose();
  return out;
}

}  // namespace

RangePrediction predict_range(const Vec3& r_m, const Quaternion& q_m, const Vec3& sigma, const Vec3& t, double age) {
  return predict_range_b2g(r_m, theta(q_m).transpose(), sigma, t, age);
}

Mekf::Mekf(const PadsConfig& config, const VehicleModel& vehicle, const Testbed& testbed, int sphere_id)
    : config_(config),
      vehicle_(vehicle),
      testbed_(testbed),
      sphere_id_(sphere_id),
      prop_(vehicle_, testbed_),
      logic_(config.logic, vehicle_, testbed_),
      tx_(Transmitters::from_testbed(testbed_)),
      speed_of_sound_(testbed_.speed_of_sound()) {
  prop_.set_saturation_config(config_.saturation);
  for (int m = 0; m <= kMaxBatch; ++m)
    chi2_gate_[static_cast<std::size_t>(m)] = chi2_quantile(config_.mekf.transmitter_gate_probability, m);
  H_.setZero();
  y_.setZero();
  r_.setZero();
  PHt_.setZero();
  S_.setZero();
  K_.setZero();
  Kt_.setZero();
  A_.setZero();
  T_.setZero();
  initialize(State{}, 0);
}

void Mekf::reset_covariance() {
  const MekfConfig& c = config_.mekf;
  P_.setZero();
  auto set = [&](int at, double sigma) { P_.diagonal().segment<3>(at).setConstant(sigma * sigma); };
  set(kPos, c.sigma0_position);
  set(kVel, c.sigma0_velocity);
  set(kAtt, c.sigma0_attitude);
  set(kGyroBias, c.sigma0_gyro_bias);
  set(kAccelBias, c.sigma0_accel_bias);
  constrain_covariance();
}

void Mekf::constrain_covariance() {
  if (!prop_.planar()) return;
  // Lab table: no roll, pitch or vertical velocity (planar motion), so neither their errors nor
  // the biases that would drive them are estimated.
  for (const int i : {kVel + 2, kAtt + 0, kAtt + 1, kGyroBias + 0, kGyroBias + 1, kAccelBias + 2}) {
    P_.row(i).setZero();
    P_.col(i).setZero();
    P_(i, i) = 1e-12;
  }
}

void Mekf::initialize(const State& s, hal::Micros t_us) {
  prop_.reset(s, t_us);
  gyro_bias_.setZero();
  accel_bias_.setZero();
  reset_covariance();
  acquired_ = !config_.acquire;
  rejected_in_a_row_ = 0;
  reacquiring_ = false;
  attitude_suspect_ = false;
  logic_.reset_jump_reference();
}

void Mekf::set_peer_state(int sphere_id, const State& s) {
  if (sphere_id < 1 || sphere_id > hal::kMaxSpheres || sphere_id == sphere_id_ || !all_finite(s)) return;
  const auto k = static_cast<std::size_t>(sphere_id - 1);
  peer_[k] = s;
  peer_[k].attitude = normalized(s.attitude);
  peer_t_us_[k] = prop_.time_us();
  peer_known_[k] = true;
}

void Mekf::propagate(const hal::ImuSample& imu) {
  const InertialPropagator::Step st = prop_.propagate(imu, gyro_bias_, accel_bias_);
  if (!st.ok) return;
  if (acquired_ && beyond_walls(testbed_, prop_.state().position)) lose();
  const double dt = st.dt;
  const MekfConfig& c = config_.mekf;
  // Error dynamics (body-frame attitude error, ω = ω_m − b_g, f = f_m − b_a):
  //   δṙ = δv,  δv̇ = −Θ̂ᵀ[f×] δθ − Θ̂ᵀ δb_a,  δθ̇ = −[ω×] δθ − δb_g,  biases random walks.
  const Mat3 b2g = theta(prop_.state().attitude).transpose();
  const Mat3 A_vt = -dt * b2g * skew(st.f_body);
  const Mat3 A_vb = -dt * b2g;
  const Mat3 C_tt = theta(spheres::propagate(Quaternion::identity(), st.mean_rate, dt));  // exp(−[ω×] dt)
  // The gyro bias drives the attitude error only along the directions the gyros measured; along a
  // saturated gyro's the rate came from Euler's equations (st.modelled projects onto them).
  const Mat3 A_tb = -dt * (Mat3::Identity() - st.modelled);
  // P ← Φ P Φᵀ exploiting Φ's structure: rows first (Φ P), then the same on the transpose.
  auto apply_rows = [&](auto& M) {
    M.template middleRows<3>(kPos) += dt * M.template middleRows<3>(kVel);
    M.template middleRows<3>(kVel) += A_vt * M.template middleRows<3>(kAtt) + A_vb * M.template middleRows<3>(kAccelBias);
    M.template middleRows<3>(kAtt) = C_tt * M.template middleRows<3>(kAtt) + A_tb * M.template middleRows<3>(kGyroBias);
  };
  apply_rows(P_);
  T_ = P_.transpose();
  apply_rows(T_);
  P_ = T_;
  const double qa = c.accel_noise * c.accel_noise, qg = c.gyro_noise * c.gyro_noise;
  // Sampling a stepwise acceleration (thruster pulses) at the IMU rate: each step change Δa falls
  // anywhere within the interval, so the integrated velocity is uncertain by Δa·δt, δt ~ U(−dt/2, dt/2).
  P_.block<3, 3>(kVel, kVel).noalias() += (dt * dt / 12.0) * st.accel_change * st.accel_change.transpose();
  // While thrusters fire, one sample of a point-sampling IMU may or may not catch a pulse: the
  // velocity increment a·dt is uncertain by a fraction of itself. Not applied below the threshold,
  // which accelerometer noise and bias alone never reach. (Both terms were tuned when the plant's
  // IMU averaged 1 ms of each 10 ms; with its period means they are conservative.)
  if (st.thrust_indicator > c.thrust_threshold) {
    const double dv = c.thrust_sampling * st.thrust_indicator * dt;
    for (int i = 0; i < 3; ++i) P_(kVel + i, kVel + i) += dv * dv;
  }
  for (int i = 0; i < 3; ++i) {
    P_(kPos + i, kPos + i) += qa * dt * dt * dt / 3.0;
    P_(kPos + i, kVel + i) += qa * dt * dt / 2.0;
    P_(kVel + i, kPos + i) += qa * dt * dt / 2.0;
    P_(kVel + i, kVel + i) += qa * dt;
    P_(kAtt + i, kAtt + i) += qg * dt;
    P_(kGyroBias + i, kGyroBias + i) += c.gyro_bias_walk * c.gyro_bias_walk * dt;
    P_(kAccelBias + i, kAccelBias + i) += c.accel_bias_walk * c.accel_bias_walk * dt;
  }
  if (st.saturated != 0) {
    // The modelled rate's error σ_ω integrates into the attitude error along the modelled
    // directions, taken fully correlated over the saturation: σ_θ ← σ_θ + σ_ω dt, i.e.
    // P_θθ += (2 σ_θ σ_ω dt + σ_ω² dt²) along them.
    const double sigma_theta = std::sqrt(std::max(0.0, P_.block<3, 3>(kAtt, kAtt).diagonal().maxCoeff()));
    const double s_w = st.rate_sigma * dt;
    P_.block<3, 3>(kAtt, kAtt) += (2.0 * sigma_theta * s_w + s_w * s_w) * st.modelled;
    // The same for the velocity and the lever-arm terms the modelled rate leaves uncertain.
    const double sigma_v = std::sqrt(std::max(0.0, P_.block<3, 3>(kVel, kVel).diagonal().maxCoeff()));
    const double s_a = st.specific_force_sigma * dt;
    P_.block<3, 3>(kVel, kVel).diagonal().array() += 2.0 * sigma_v * s_a + s_a * s_a;
    attitude_suspect_ = true;
  }
  constrain_covariance();
}

void Mekf::lose() {
  acquired_ = false;
  reacquiring_ = true;
  rejected_in_a_row_ = 0;
  prop_.hold(held_position(testbed_, prop_.state().position));
}

bool Mekf::acquire(const hal::TofFrame& frame, UpdateReport& rep) {
  const MemorylessSolver::Result& res = logic_.run(frame, prop_.history(), false);
  rep.vectors_used = res.vectors;
  if (res.attitude.lambda0 > 0.0)
    rep.eigenvalue_gap = (res.attitude.lambda_max - res.attitude.lambda_second) / res.attitude.lambda0;
  if (res.rough.ok) fixes_.observe(res.rough.r, frame.flash_t_us);
  if (!res.rough.ok || !res.attitude.ok) return false;
  const State before = prop_.state();
  // After a loss the propagated velocity is what lost the estimate: restart from the fixes' one
  // (fix_velocity.hpp), at rest without two of them.
  const Vec3 dv = reacquiring_ ? Vec3(fixes_.velocity(frame.flash_t_us) - before.velocity) : Vec3::Zero();
  prop_.release();
  prop_.apply_correction(res.rough.r - before.position, dv, res.attitude.q);
  prop_.history().commit();
  reset_covariance();
  acquired_ = true;
  rejected_in_a_row_ = 0;
  if (reacquiring_) ++reacquisitions_;
  reacquiring_ = false;
  rep.attitude_updated = true;
  rep.status = UpdateStatus::Acquired;
  return true;
}

double Mekf::attitude_sigma() const {
  return std::sqrt(std::max(0.0, P_.block<3, 3>(kAtt, kAtt).diagonal().maxCoeff()));
}

bool Mekf::reset_attitude(const hal::TofFrame& frame, UpdateReport& rep) {
  const MemorylessSolver::Result& res = logic_.run(frame, prop_.history(), false);
  if (!res.rough.ok || !res.attitude.ok) return false;
  prop_.apply_correction(Vec3::Zero(), Vec3::Zero(), res.attitude.q);
  prop_.history().commit();
  // The new attitude error is that of a memoryless solution, uncorrelated with the rest.
  P_.middleRows<3>(kAtt).setZero();
  P_.middleCols<3>(kAtt).setZero();
  P_.block<3, 3>(kAtt, kAtt) = Mat3::Identity() * (config_.mekf.sigma0_attitude * config_.mekf.sigma0_attitude);
  constrain_covariance();
  rep.attitude_updated = true;
  rep.vectors_used = res.vectors;
  return true;
}

void Mekf::inject(const Eigen::Matrix<double, kMekfStates, 1>& dx) {
  const Quaternion q = prop_.state().attitude;
  const Quaternion q_new = normalized(compose(small_rotation(dx.segment<3>(kAtt)), q));  // q = δq * q̂
  prop_.apply_correction(dx.segment<3>(kPos), dx.segment<3>(kVel), q_new);
  gyro_bias_ += dx.segment<3>(kGyroBias);
  accel_bias_ += dx.segment<3>(kAccelBias);
  if (prop_.planar()) {
    gyro_bias_.head<2>().setZero();
    accel_bias_.z() = 0.0;
  }
}

int Mekf::update_transmitter(int t, const Vec3& tx_pos, const Vec3& tx_pointing, double extra_variance,
                             UpdateReport& rep) {
  const MekfConfig& c = config_.mekf;
  const hal::Micros now = prop_.time_us();
  const hal::Micros epoch = reception_time_us(ranges_, tx_, t);
  const Snapshot pose = prop_.history().at(epoch);
  const double age = static_cast<double>(now - epoch) * 1e-6;
  const Mat3 b2g = theta(pose.attitude).transpose();
  const double cos_phi_max = std::cos(c.max_receiver_angle), cos_psi_max = std::cos(c.max_transmitter_angle);
  const double gate2 = c.range_gate_sigma * c.range_gate_sigma;
  int m = 0;
  for (int f = 0; f < face_count(vehicle_); ++f) {
    const Vec3 normal = b2g * vehicle_.faces[static_cast<std::size_t>(f)].normal();
    for (int r = 0; r < receivers_on(vehicle_, f); ++r) {
      if (!ranges_.has(t, f, r)) continue;
      const RangePrediction pred = predict_range_b2g(pose.position, b2g, receiver_body(vehicle_, f, r), tx_pos, age);
      const double cos_phi = normal.dot(pred.u), cos_psi = -pred.u.dot(tx_pointing);
      if (!(pred.range > 0.0) || cos_phi < cos_phi_max || cos_psi < cos_psi_max) {
        ++rep.ranges_rejected;
        continue;
      }
      // Step 11 with the predicted angles and range (3.5.1: the rough estimate the bias needs).
      const double bias = config_.bias_table(std::acos(std::min(1.0, cos_phi)), std::acos(std::min(1.0, cos_psi)), pred.range);
      const double innovation = ranges_.range[t][f][r] - bias - pred.range;
      const double var = c.range_sigma * c.range_sigma + extra_variance;
      PHt_.col(m).noalias() = P_.lazyProduct(pred.h.transpose());  // P hᵀ, kept for the batch
      const double s = pred.h.dot(PHt_.col(m)) + var;
      if (!std::isfinite(innovation) || !(innovation * innovation <= gate2 * s)) {
        ++rep.ranges_rejected;
        continue;
      }
      H_.row(m) = pred.h;
      y_[m] = innovation;
      r_[m] = var;
      ++m;
    }
  }
  if (m == 0) return 0;
  // Batch of this transmitter: S = H P Hᵀ + R, χ² gate, K = P Hᵀ S⁻¹, Joseph form.
  double* S = S_.data();  // used as a row-major m×m buffer
  for (int a = 0; a < m; ++a)
    for (int b = 0; b <= a; ++b) {
      const double v = H_.row(a).dot(PHt_.col(b)) + (a == b ? r_[a] : 0.0);
      S[a * m + b] = v;
      S[b * m + a] = v;
    }
  if (!detail::cholesky(S, m)) {
    rep.ranges_rejected += m;
    return 0;
  }
  std::array<double, kMaxBatch> w{};
  for (int a = 0; a < m; ++a) w[static_cast<std::size_t>(a)] = y_[a];
  detail::forward_substitute(S, m, w.data(), 1);
  double chi2 = 0.0;
  for (int a = 0; a < m; ++a) chi2 += w[static_cast<std::size_t>(a)] * w[static_cast<std::size_t>(a)];
  if (!(chi2 <= chi2_gate_[static_cast<std::size_t>(m)])) {
    ++rep.transmitters_rejected;
    rep.ranges_rejected += m;
    return 0;
  }
  // Kᵀ = S⁻¹ (P Hᵀ)ᵀ, all 15 right-hand sides at once (Kt_ is m×15, row-major).
  double* Kt = Kt_.data();
  for (int a = 0; a < m; ++a)
    for (int i = 0; i < kMekfStates; ++i) Kt[a * kMekfStates + i] = PHt_(i, a);
  detail::cholesky_solve(S, m, Kt, kMekfStates);
  for (int a = 0; a < m; ++a)
    for (int i = 0; i < kMekfStates; ++i) K_(i, a) = Kt[a * kMekfStates + i];
  const Eigen::Matrix<double, kMekfStates, 1> dx = K_.leftCols(m).lazyProduct(y_.head(m));
  // Joseph form P⁺ = A P Aᵀ + K R Kᵀ, A = I − K H. A P is formed as P − K (P Hᵀ)ᵀ (the same
  // product, cheaper), then only the lower triangle of the symmetric result is computed.
  A_.setIdentity();
  A_.noalias() -= K_.leftCols(m).lazyProduct(H_.topRows(m));
  T_ = P_;
  T_.noalias() -= K_.leftCols(m).lazyProduct(PHt_.leftCols(m).transpose());
  MekfMatrix Pn;
  for (int i = 0; i < kMekfStates; ++i)
    for (int j = 0; j <= i; ++j) {
      double v = T_.row(i).dot(A_.row(j));
      for (int a = 0; a < m; ++a) v += r_[a] * K_(i, a) * K_(j, a);
      Pn(i, j) = v;
      Pn(j, i) = v;
    }
  if (!dx.allFinite() || !Pn.allFinite()) {
    rep.ranges_rejected += m;
    return 0;
  }
  P_ = Pn;
  inject(dx);
  constrain_covariance();
  rep.ranges_used += m;
  return m;
}

UpdateReport Mekf::update(const hal::TofFrame& frame) {
  UpdateReport rep;
  bool just_acquired = false;
  if (!acquired_) {
    if (!acquire(frame, rep)) {
      rep.status = UpdateStatus::NotAcquired;
      for (int t = 0; t < hal::kBeacons; ++t)
        for (int f = 0; f < kFaces; ++f) rep.ranges_received += __builtin_popcount(frame.valid[t][f]);
      rep.ranges_rejected = rep.ranges_received;
      return rep;
    }
    just_acquired = true;
  } else if (attitude_suspect_ && attitude_sigma() > config_.mekf.sigma0_attitude) {
    reset_attitude(frame, rep);
  }
  // Steps 1–2 for every transmitter; the rest of the logic is replaced by the χ² gates.
  const StepCount s1 = tof_to_ranges(frame, speed_of_sound_, tx_, ranges_, 0, kTx - 1);
  const StepCount s2 = range_gate(ranges_, config_.logic.range_min, config_.logic.range_max);
  rep.ranges_rejected += s1.rejected + s2.rejected;
  int beacons_heard = 0, wall_ranges = 0;
  for (int t = 0; t < hal::kBeacons; ++t) {
    if (ranges_.count(t) == 0) continue;
    ++beacons_heard;
    wall_ranges += ranges_.count(t);
    update_transmitter(t, tx_.position[static_cast<std::size_t>(t)], tx_.pointing[static_cast<std::size_t>(t)], 0.0, rep);
  }
  const int wall_used = rep.ranges_used;
  // Inter-sphere ranges (6.3): the peer's transmitter face, from its shared state.
  for (int k = 0; k < hal::kMaxSpheres; ++k) {
    const int t = hal::kBeacons + k;
    const auto ks = static_cast<std::size_t>(k);
    if (ranges_.count(t) == 0) continue;
    if (!config_.mekf.inter_sphere || !peer_known_[ks] || k + 1 == sphere_id_) {
      rep.ranges_rejected += ranges_.count(t);
      continue;
    }
    const hal::Micros epoch = reception_time_us(ranges_, tx_, t);
    const double dt = static_cast<double>(epoch - peer_t_us_[ks]) * 1e-6;
    const State& p = peer_[ks];
    const Quaternion q = normalized(spheres::propagate(p.attitude, p.rate, dt));
    const Mat3 b2g = theta(q).transpose();
    const ReceiverFace& face = vehicle_.faces[static_cast<std::size_t>(vehicle_.transmitter_face)];
    const Vec3 pos = p.position + p.velocity * dt + b2g * face.center;
    const int before = rep.ranges_used;
    update_transmitter(t, pos, b2g * face.normal(), config_.mekf.peer_sigma * config_.mekf.peer_sigma, rep);
    rep.inter_sphere_used += rep.ranges_used - before;
  }
  rep.ranges_received = s1.kept + s1.rejected;
  prop_.history().commit();
  rep.accepted = rep.ranges_used > 0;
  if (just_acquired) {
    rep.status = UpdateStatus::Acquired;
    rep.accepted = true;
  } else {
    rep.status = rep.accepted ? UpdateStatus::Ok : (beacons_heard > 0 ? UpdateStatus::Rejected : UpdateStatus::NoMeasurements);
  }
  // Divergence guard: update after update the estimate explains too few of the wall beacons' ranges
  // (all of them rejected, or it settled where only a few fit: a false minimum a start ≥ 0.5 m
  // off can reach) → acquire again. A healthy update uses nearly all of them (echoes, grazing angles).
  const bool unusable = beacons_heard >= 3 && wall_used < config_.mekf.reacquire_min_used * wall_ranges;
  if (!just_acquired && unusable) {
    // The memoryless fix of this frame, for the velocity a re-acquisition would restart from.
    if (const MemorylessSolver::Result& fix = logic_.run(frame, prop_.history(), false); fix.rough.ok)
      fixes_.observe(fix.rough.r, frame.flash_t_us);
    if (++rejected_in_a_row_ >= config_.mekf.reacquire_after) {
      lose();
      UpdateReport again;
      if (acquire(frame, again)) {
        rep.status = UpdateStatus::Acquired;
        rep.accepted = true;
        rep.attitude_updated = true;
      }
    }
  } else if (!unusable) {
    rejected_in_a_row_ = 0;
  }
  if (attitude_suspect_ && !prop_.saturated() && attitude_sigma() <= config_.mekf.sigma0_attitude) attitude_suspect_ = false;
  return rep;
}

}  // namespace spheres::estimation
