// The second PADS filter (Sections 3.5.1 and 6.3: "incorporate attitude into the Kalman filter",
// "an incremental Kalman filter", "direct inter-sphere ranges"): a multiplicative extended Kalman
// filter. Nominal state r, v, q, gyro bias b_g, accelerometer bias b_a; 15-entry error state
// δx = [δr δv δθ δb_g δb_a] with the attitude error in the body frame, Θ_true = (I − [δθ×]) Θ̂,
// i.e. q_true = δq(δθ) * q̂. Each transmitter's ranges are one sequential update, tightly coupled
// (each receiver's lever arm σ_hi, Eq. 3.59), bias-corrected from the table with the predicted
// angles, χ²-gated per range and per transmitter, with the Joseph-form covariance update.
// While a gyro is saturated the rate about its axis comes from Euler's equations and the
// commanded torque, the attitude error there no longer follows the gyro bias, and the attitude
// covariance grows with the modelled rate's uncertainty, so the next global update corrects it;
// past the linear range (1σ above sigma0_attitude) the update first takes the memoryless attitude.
#pragma once

#include "spheres/estimation/estimator.hpp"
#include "spheres/estimation/fix_velocity.hpp"
#include "spheres/estimation/memoryless.hpp"

namespace spheres::estimation {

constexpr int kMekfStates = 15;
using MekfMatrix = Eigen::Matrix<double, kMekfStates, kMekfStates>;
using MekfRow = Eigen::Matrix<double, 1, kMekfStates>;

/// Error-state index blocks.
enum MekfIndex : int { kPos = 0, kVel = 3, kAtt = 6, kGyroBias = 9, kAccelBias = 12 };

/// Predicted range and its row of H for receiver σ (body) of a sphere whose pose at reception is
/// (r_m, q_m), `age` seconds before the filter time, to a transmitter at t:
///   λ = |t − r_m − Θᵀ(q_m) σ|,  u = (t − p)/λ,
///   ∂λ/∂δr = −uᵀ, ∂λ/∂δv = uᵀ·age (r_m = r − v·age), ∂λ/∂δθ = uᵀ Θᵀ [σ×], ∂λ/∂δb_g = ∂λ/∂δθ · age.
struct RangePrediction {
  double range = 0.0;
  Vec3 u = Vec3::Zero();  ///< unit vector receiver → transmitter, global
  MekfRow h = MekfRow::Zero();
};
RangePrediction predict_range(const Vec3& r_m, const Quaternion& q_m, const Vec3& sigma, const Vec3& t, double age);

/// χ² quantile for `dof` degrees of freedom at probability p (Wilson–Hilferty; used to build the
/// gate table at construction).
double chi2_quantile(double p, int dof);

class Mekf final : public Estimator {
 public:
  Mekf(const PadsConfig& config, const VehicleModel& vehicle, const Testbed& testbed, int sphere_id);

  const char* name() const override { return "mekf"; }
  void initialize(const State& s, hal::Micros t_us) override;
  void propagate(const hal::ImuSample& imu) override;
  UpdateReport update(const hal::TofFrame& frame) override;
  void set_peer_state(int sphere_id, const State& s) override;
  const State& state() const override { return prop_.state(); }
  hal::Micros time_us() const override { return prop_.time_us(); }
  Mat3 position_covariance() const override { return P_.topLeftCorner<3, 3>(); }
  bool acquired() const override { return acquired_; }
  bool lost() const override { return reacquiring_; }
  void set_commanded_torque(const Vec3& torque_body_nm) override { prop_.set_torque(torque_body_nm); }
  bool gyro_saturated() const override { return prop_.saturated(); }
  std::uint64_t reacquisitions() const override { return reacquisitions_; }

  const MekfMatrix& covariance() const { return P_; }
  const Vec3& gyro_bias() const { return gyro_bias_; }
  const Vec3& accel_bias() const { return accel_bias_; }

 private:
  static constexpr int kMaxBatch = kFaces * kRx;  ///< ranges of one transmitter
  void reset_covariance();
  void constrain_covariance();
  bool acquire(const hal::TofFrame& frame, UpdateReport& report);
  /// After a gyro saturated, when the attitude's 1σ exceeds sigma0_attitude: the attitude from this
  /// frame's memoryless solution (steps 1–10, iterated from the propagated attitude), the attitude
  /// covariance reset to sigma0_attitude. Position, velocity and biases are kept.
  bool reset_attitude(const hal::TofFrame& frame, UpdateReport& report);
  double attitude_sigma() const;
  /// One transmitter's sequential update. Returns the ranges used (0: none or rejected).
  int update_transmitter(int t, const Vec3& tx_pos, const Vec3& tx_pointing, double extra_variance,
                         UpdateReport& report);
  void inject(const Eigen::Matrix<double, kMekfStates, 1>& dx);

  PadsConfig config_;
  VehicleModel vehicle_;
  Testbed testbed_;
  int sphere_id_;
  InertialPropagator prop_;
  MemorylessSolver logic_;
  Transmitters tx_;
  double speed_of_sound_;
  MekfMatrix P_;
  Vec3 gyro_bias_ = Vec3::Zero();
  Vec3 accel_bias_ = Vec3::Zero();
  bool acquired_ = false;
  int rejected_in_a_row_ = 0;
  void lose();  ///< drop the estimate: re-acquire, holding the position (lost_estimate.hpp)
  bool reacquiring_ = false;
  FixVelocity fixes_;  ///< memoryless fixes of unusable updates: the velocity a re-acquisition restarts from
  bool attitude_suspect_ = false;  ///< a gyro saturated and the attitude's covariance has not come back
  std::uint64_t reacquisitions_ = 0;
  std::array<double, kMaxBatch + 1> chi2_gate_{};
  std::array<State, hal::kMaxSpheres> peer_{};
  std::array<hal::Micros, hal::kMaxSpheres> peer_t_us_{};
  std::array<bool, hal::kMaxSpheres> peer_known_{};
  RangeSet ranges_;

  // Per-transmitter batch buffers (fixed size: no allocation in update()).
  Eigen::Matrix<double, kMaxBatch, kMekfStates> H_;
  Eigen::Matrix<double, kMaxBatch, 1> y_;
  Eigen::Matrix<double, kMaxBatch, 1> r_;   ///< measurement variances
  Eigen::Matrix<double, kMekfStates, kMaxBatch> PHt_;
  Eigen::Matrix<double, kMaxBatch, kMaxBatch> S_;
  Eigen::Matrix<double, kMekfStates, kMaxBatch> K_;
  Eigen::Matrix<double, kMaxBatch * kMekfStates, 1> Kt_;  ///< Kᵀ, row-major m×15 work buffer
  Eigen::Matrix<double, kMekfStates, kMekfStates, Eigen::RowMajor> A_, T_;
};

}  // namespace spheres::estimation
