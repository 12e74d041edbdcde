// The reference's PADS (Ch. 3): propagation at each IMU sample (Eqs. 3.53–3.58, covariance Eq. 3.36)
// and the global update of Section 3.5 — steps 1–10 (MemorylessSolver), the bias correction of
// step 11 and the position/velocity EKF update of step 12 (Eqs. 3.37–3.39, H of 3.62–3.69).
// The attitude is memoryless: each accepted q-method solution replaces the propagated one.
// Additions to the reference: while a gyro is saturated the propagated rate comes from Euler's equations
// and the commanded torque, and the next update iterates steps 8–10 from the propagated attitude
// (as an acquisition does) instead of trusting it; after `thesis.reacquire_after` global updates
// in a row that heard at least three beacons and still could not be used, the filter restarts
// from the memoryless fix (the acquisition path) and counts a re-acquisition.
#pragma once

#include "spheres/estimation/estimator.hpp"
#include "spheres/estimation/fix_velocity.hpp"
#include "spheres/estimation/memoryless.hpp"

namespace spheres::estimation {

class ThesisFilter final : public Estimator {
 public:
  ThesisFilter(const PadsConfig& config, const VehicleModel& vehicle, const Testbed& testbed, int sphere_id);

  const char* name() const override { return "thesis"; }
  void initialize(const State& s, hal::Micros t_us) override;
  void propagate(const hal::ImuSample& imu) override;
  UpdateReport update(const hal::TofFrame& frame) override;
  void set_peer_state(int, const State&) override {}  // the reference used the wall beacons only
  const State& state() const override { return prop_.state(); }
  hal::Micros time_us() const override { return prop_.time_us(); }
  Mat3 position_covariance() const override { return P_.topLeftCorner<3, 3>(); }
  bool acquired() const override { return acquired_; }
  bool lost() const override { return reacquiring_; }
  void set_commanded_torque(const Vec3& torque_body_nm) override { prop_.set_torque(torque_body_nm); }
  bool gyro_saturated() const override { return prop_.saturated(); }
  std::uint64_t reacquisitions() const override { return reacquisitions_; }

  const Mat6& covariance() const { return P_; }  ///< position/velocity (Eq. 3.36)
  /// Unusable global updates in a row (the re-acquisition counter).
  int unusable_in_a_row() const { return unusable_in_a_row_; }

 private:
  void initialize_covariance();
  UpdateReport update_once(const hal::TofFrame& frame);
  PadsConfig config_;
  VehicleModel vehicle_;
  Testbed testbed_;
  InertialPropagator prop_;
  MemorylessSolver logic_;
  Mat6 P_;
  bool acquired_ = false;
  bool attitude_suspect_ = false;  ///< a gyro saturated since the last memoryless attitude
  void lose();  ///< drop the estimate: re-acquire, holding the position (lost_estimate.hpp)
  bool reacquiring_ = false;       ///< acquired_ was dropped by the re-acquisition path
  int unusable_in_a_row_ = 0;
  std::uint64_t reacquisitions_ = 0;
  FixVelocity fixes_;  ///< the memoryless fixes' velocity: what a re-acquisition restarts from
  MeasurementList meas_;
};

}  // namespace spheres::estimation
