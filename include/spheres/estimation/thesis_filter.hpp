// The reference's PADS (Ch. 3): propagation at each IMU sample (Eqs. 3.53–3.58, covariance Eq. 3.36)
// and the global update of Section 3.5 — steps 1–10 (MemorylessSolver), the bias correction of
// step 11 and the position/velocity EKF update of step 12 (Eqs. 3.37–3.39, H of 3.62–3.69).
// The attitude is memoryless: each accepted q-method solution replaces the propagated one.
#pragma once

#include "spheres/estimation/estimator.hpp"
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

  const Mat6& covariance() const { return P_; }  ///< position/velocity (Eq. 3.36)

 private:
  void initialize_covariance();
  PadsConfig config_;
  VehicleModel vehicle_;
  Testbed testbed_;
  InertialPropagator prop_;
  MemorylessSolver logic_;
  Mat6 P_;
  bool acquired_ = false;
  MeasurementList meas_;
  EkfWorkspace ws_;
};

}  // namespace spheres::estimation
