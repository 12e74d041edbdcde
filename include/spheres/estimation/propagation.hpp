// PADS propagation at each IMU sample (Section 3.4.2, Eqs. 3.53–3.58) shared by both filters:
// gyro rates → quaternion (exact for the interval's mean rate, A.27–A.28), accelerometer specific
// force → acceleration of the body origin in the global frame (the ω-dependent lever-arm terms of
// 3.2.1 removed, rotated with Θᵀ, the testbed's gravity added back), ṙ = v (Eq. 3.52), and the
// position/velocity covariance of Eq. 3.36. A short history of propagated states lets a global
// update evaluate each beacon's ranges at the moment its ultrasound arrived.
//
// Gyro saturation: a rate gyro clips at ±gyro_range (Section 3.2.1: the BEI Gyrochip II
// measures ±50°/s). While a sample has a saturated gyro (its hal::ImuSample::gyro_saturated bit,
// or a reading at the range) the rate along that gyro's axis is not measured: it is propagated
// with Euler's equations, Eqs. 3.44–3.47 (J ω̇ = −[ω×] J ω + m, J about the centre of mass from
// the vehicle model, m the commanded thruster torque, set_torque()) — the use of Eq. 3.49 that
// 3.4.2 names besides simulation — while the unsaturated gyros still fix the rate along their own
// axes. A saturated reading also bounds the rate: the truth lies beyond the range, so a modelled
// rate short of it is raised to it.
#pragma once

#include <array>
#include <cstdint>

#include "spheres/hal/types.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/model/state.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::estimation {

/// One propagated state, time-stamped on the onboard clock.
struct Snapshot {
  hal::Micros t_us = 0;
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Quaternion attitude;
  Vec3 rate = Vec3::Zero();
};

/// Ring of the last kSize propagated states (0.64 s at 100 Hz). at(t) interpolates (or extrapolates
/// with the end state's velocity and rate); corrections made by an update are applied lazily:
/// position += dr − dv (t_ref − t), velocity += dv, attitude ← q * dg (dg a global-frame rotation,
/// Θ(q * dg) = Θ(q)Θ(dg), which is consistent for every past attitude), until commit().
class StateHistory {
 public:
  static constexpr int kSize = 64;

  void clear();
  void push(const Snapshot& s);
  bool empty() const { return count_ == 0; }
  int size() const { return count_; }
  Snapshot newest() const;
  Snapshot at(hal::Micros t_us) const;

  void correct(const Vec3& dr, const Vec3& dv, const Quaternion& dg, hal::Micros t_ref_us);
  void commit();

 private:
  Snapshot raw(int i) const;  ///< i = 0 oldest .. count_-1 newest, uncorrected
  Snapshot corrected(const Snapshot& s) const;
  std::array<Snapshot, kSize> ring_{};
  int head_ = 0;   ///< next slot to write
  int count_ = 0;
  bool pending_ = false;
  Vec3 dr_ = Vec3::Zero(), dv_ = Vec3::Zero();
  Quaternion dg_;
  hal::Micros t_ref_us_ = 0;
};

/// The global-frame correction dg with q_new = q_old * dg (for StateHistory::correct).
inline Quaternion global_correction(const Quaternion& q_old, const Quaternion& q_new) {
  return normalized(compose(inverse(normalized(q_old)), normalized(q_new)));
}

/// Section 3.2.1: the specific force at the body origin (body frame) from the three single-axis
/// accelerometers. Accelerometer i at p_i (body) along a_i reads a_iᵀ(f₀ + ω̇×p_i + ω×(ω×p_i)) plus
/// its bias; the lever-arm terms are removed and the three axes solved for f₀.
class LeverArm {
 public:
  explicit LeverArm(const VehicleModel& v);
  Vec3 origin_specific_force(const std::array<double, 3>& accel, const Vec3& bias, const Vec3& w, const Vec3& wdot) const;
  /// The same, and in `without_wdot` what it gives with ω̇ = 0 (bit for bit as a second call),
  /// sharing the centripetal terms.
  Vec3 origin_specific_force(const std::array<double, 3>& accel, const Vec3& bias, const Vec3& w, const Vec3& wdot,
                             Vec3& without_wdot) const;
  /// Body rate from the three gyros (their axes solved for ω), minus a body-frame bias.
  Vec3 body_rate(const std::array<double, 3>& gyro, const Vec3& bias) const;
  /// ∂f₀/∂(accelerometer bias vector): −A⁻¹ (A the accelerometer axes as rows).
  const Mat3& accel_axes_inverse() const { return accel_inv_; }

 private:
  std::array<Vec3, 3> pos_;
  std::array<Vec3, 3> axis_;
  Mat3 accel_inv_ = Mat3::Identity();
  Mat3 gyro_inv_ = Mat3::Identity();
};

/// Gravity, global frame: zero in the volume; on the lab table g = 9.80665 m/s² along the vertical,
/// which the testbed's documented table slope (LabTable::tilt, part of the lab's geometry like the
/// beacon positions) tilts against the table plane z = const. The accelerometers then read +g up.
Vec3 testbed_gravity(const Testbed& tb);

/// The uncertainty of the rate model used while a gyro is saturated (the table's
/// `pads: {saturation: {...}}`). The modelled rate's 1σ starts at rate_sigma0 and grows by
/// (torque_sigma·|J⁻¹m| + accel_sigma) per second saturated; the attitude error it causes grows by
/// that 1σ per second (the MEKF's attitude covariance follows it).
struct SaturationConfig {
  /// Relative 1σ of the torque the thrusters deliver against the commanded one: the 2 % thrust
  /// scatter, the 5 ms solenoid delay charged on each opening (5 % of a 100 ms period), the
  /// propellant's share of the inertia, pulses seen as a period's mean.
  double torque_sigma = 0.1;
  /// [rad/s²] 1σ of angular acceleration the commanded torque does not explain (a mixer that
  /// saturates another axis, a torque handed over late); a twentieth of one flight couple's 0.88 rad/s².
  double accel_sigma = 0.05;
  /// [rad/s] 1σ of the modelled rate when saturation begins (the measured rate had just reached the
  /// range; a 10 ms sample at ≤ 1 rad/s² leaves 0.01 rad/s, doubled).
  double rate_sigma0 = 0.02;
};

/// The propagation of Section 3.4.2 for one sphere.
class InertialPropagator {
 public:
  InertialPropagator(const VehicleModel& v, const Testbed& tb);

  /// What one IMU sample did (inputs of the filters' covariance propagation).
  struct Step {
    bool ok = false;               ///< false: sample not used (not newer, or not finite)
    double dt = 0.0;               ///< [s] since the previous sample
    Vec3 rate = Vec3::Zero();      ///< ω at the sample, bias removed [rad/s]
    Vec3 mean_rate = Vec3::Zero(); ///< ω over the interval (used for the quaternion)
    Vec3 f_body = Vec3::Zero();    ///< specific force at the origin, body [m/s²]
    Vec3 accel = Vec3::Zero();     ///< acceleration of the origin over the interval, global [m/s²]
    Vec3 accel_change = Vec3::Zero();  ///< sampled acceleration now minus at the previous sample, global
    /// |acceleration| at the sample without the ω̇ × r terms, whose finite-difference noise (~1 cm/s²)
    /// would hide whether thrusters fire [m/s²].
    double thrust_indicator = 0.0;
    std::uint8_t saturated = 0;    ///< bit i: gyro i was saturated in this sample
    /// Projector onto the body directions whose rate came from Euler's equations (zero when no gyro
    /// was saturated; the identity's diagonal entries for saturated gyros on the body axes).
    Mat3 modelled = Mat3::Zero();
    double rate_sigma = 0.0;       ///< [rad/s] 1σ of the modelled rate (0 when none is modelled)
    /// [m/s²] 1σ of the origin's specific force that the modelled rate leaves: the lever-arm terms
    /// ω̇ × p + ω × (ω × p) of 3.2.1 with ω and ω̇ uncertain, |p| the farthest accelerometer,
    /// |p| (2|ω| σ_ω + σ_ω̇).
    double specific_force_sigma = 0.0;
  };

  void reset(const State& s, hal::Micros t_us);
  /// Propagates the state to imu.t_us. Biases are body-frame values the MEKF estimates (thesis: 0).
  Step propagate(const hal::ImuSample& imu, const Vec3& gyro_bias, const Vec3& accel_bias);
  /// Replaces the current state (after an update), keeping the history consistent.
  void apply_correction(const Vec3& dr, const Vec3& dv, const Quaternion& q_new);
  /// A filter that has lost the sphere holds its position here with zero velocity until it
  /// acquires again (lost_estimate.hpp): the attitude and rate go on from the gyros, but integrating
  /// the accelerometers on a velocity nobody knows only carries the estimate off (kilometres in a
  /// minute of spin past the gyro range). release() ends the hold.
  void hold(const Vec3& position);
  void release() { hold_ = false; }
  bool holding() const { return hold_; }
  /// Planar lab motion: yaw-only attitude and rate, no vertical velocity.
  void constrain(State& s) const;
  /// The body-frame torque [N m] the thrusters are commanded to produce (Euler's equations while a
  /// gyro is saturated). Each axis is limited to what the thrusters can produce about it; a
  /// non-finite torque is taken as zero.
  void set_torque(const Vec3& torque_body);
  const Vec3& torque() const { return torque_; }
  /// Whether set_torque() was ever called. Until it is, the torque is unknown: Euler's equations
  /// run torque-free and the modelled rate's uncertainty grows at the largest angular
  /// acceleration the thrusters can produce.
  bool torque_known() const { return torque_known_; }
  void set_saturation_config(const SaturationConfig& n) { noise_ = n; }
  /// Whether the last sample used had a saturated gyro.
  bool saturated() const { return saturated_ != 0; }
  /// ω̇ of Euler's equations, I⁻¹(τ − ω × Iω) with the current torque [rad/s²].
  Vec3 euler_acceleration(const Vec3& w) const;
  /// Largest torque the thrusters produce about +axis (max) and −axis (min), body frame [N m].
  const Vec3& torque_max() const { return torque_max_; }
  const Vec3& torque_min() const { return torque_min_; }

  const State& state() const { return state_; }
  hal::Micros time_us() const { return t_us_; }
  StateHistory& history() { return history_; }
  const StateHistory& history() const { return history_; }
  const LeverArm& lever_arm() const { return lever_; }
  const Vec3& gravity() const { return gravity_; }
  bool planar() const { return planar_; }
  /// Longest interval over which ω̇ is taken from successive gyro samples [s]; beyond it ω̇ = 0.
  static constexpr double kMaxDifferenceInterval = 0.05;

 private:
  bool all_finite_state() const;
  /// The body rate of a sample with saturated gyros (mask `sat`): Euler's equations from the
  /// previous rate over dt, then the unsaturated gyros' readings and the saturated ones' bounds.
  Vec3 modelled_rate(const std::array<double, 3>& gyro, const Vec3& gyro_bias, std::uint8_t sat, double dt,
                     Mat3& modelled) const;
  LeverArm lever_;
  bool hold_ = false;
  Vec3 hold_position_ = Vec3::Zero();
  std::array<Vec3, 3> gyro_axis_;
  double gyro_range_ = 0.0;
  Mat3 inertia_ = Mat3::Identity();
  Mat3 inertia_inv_ = Mat3::Identity();
  Vec3 torque_max_ = Vec3::Zero(), torque_min_ = Vec3::Zero();
  Vec3 torque_ = Vec3::Zero();
  bool torque_known_ = false;
  double max_angular_acceleration_ = 0.0;
  double lever_max_ = 0.0;  ///< farthest accelerometer from the body origin [m]  ///< |J⁻¹ m| of the strongest single-axis couple [rad/s²]
  SaturationConfig noise_;
  std::uint8_t saturated_ = 0;
  double rate_sigma_ = 0.0;
  Vec3 gravity_;
  bool planar_;
  State state_;
  hal::Micros t_us_ = 0;
  bool have_sample_ = false;
  Vec3 last_rate_ = Vec3::Zero();
  Vec3 last_accel_ = Vec3::Zero();
  StateHistory history_;
};

/// Eq. 3.36 with F of Eq. 3.58 and Q = diag(q_r I, q_v I) integrated exactly over dt:
/// P ← Φ P Φᵀ + Q_d, Φ = [I dt·I; 0 I], Q_d = [(q_r dt + q_v dt³/3) I, q_v dt²/2 I; q_v dt²/2 I, q_v dt I].
void propagate_pv_covariance(Mat6& P, double dt, double q_position, double q_velocity);

}  // namespace spheres::estimation
