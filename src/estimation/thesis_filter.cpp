#include "spheres/estimation/thesis_filter.hpp"

namespace spheres::estimation {

ThesisFilter::ThesisFilter(const PadsConfig& config, const VehicleModel& vehicle, const Testbed& testbed, int)
    : config_(config),
      vehicle_(vehicle),
      testbed_(testbed),
      prop_(vehicle_, testbed_),
      logic_(config.logic, vehicle_, testbed_) {
  initialize(State{}, 0);
}

void ThesisFilter::initialize(const State& s, hal::Micros t_us) {
  prop_.reset(s, t_us);
  initialize_covariance();
  acquired_ = !config_.acquire;
  logic_.reset_jump_reference();
}

void ThesisFilter::propagate(const hal::ImuSample& imu) {
  const InertialPropagator::Step st = prop_.propagate(imu, Vec3::Zero(), Vec3::Zero());
  if (st.ok) propagate_pv_covariance(P_, st.dt, config_.thesis.q_position, config_.thesis.q_velocity);  // Eq. 3.36
}

UpdateReport ThesisFilter::update(const hal::TofFrame& frame) {
  UpdateReport rep;
  const MemorylessSolver::Result& res = logic_.run(frame, prop_.history(), acquired_);  // steps 1–10
  rep.ranges_received = res.received;
  rep.ranges_rejected = res.rejected;
  rep.vectors_used = res.vectors;
  if (res.attitude.lambda0 > 0.0)
    rep.eigenvalue_gap = (res.attitude.lambda_max - res.attitude.lambda_second) / res.attitude.lambda0;
  if (res.jump_rejected) {
    rep.status = UpdateStatus::JumpRejected;
    return rep;
  }
  if (!res.rough.ok) {
    rep.status = acquired_ ? UpdateStatus::NoMeasurements : UpdateStatus::NotAcquired;
    return rep;
  }

  EpochPoses& poses = logic_.poses();
  const State before = prop_.state();
  if (!acquired_) {
    if (!res.attitude.ok) {
      rep.status = UpdateStatus::NotAcquired;
      return rep;
    }
    // Acquisition: position and attitude from the memoryless solution, covariance P(0).
    prop_.apply_correction(res.rough.r - before.position, Vec3::Zero(), res.attitude.q);
    initialize_covariance();
    acquired_ = true;
    rep.status = UpdateStatus::Acquired;
    rep.attitude_updated = true;
  } else if (res.attitude.ok) {
    // Step 10's memoryless attitude replaces the propagated one (Section 3.3, 3.4).
    prop_.apply_correction(Vec3::Zero(), Vec3::Zero(), res.attitude.q);
    rep.attitude_updated = true;
  }
  const State after = prop_.state();
  shift_poses(poses, after.position - before.position, Vec3::Zero(), global_correction(before.attitude, after.attitude));

  // 11. bias correction; 12. EKF update of position and velocity.
  RangeSet& ranges = logic_.ranges();
  bias_correction(ranges, logic_.pairs(), config_.bias_table);
  order_measurements(ranges, logic_.pairs(), meas_);
  Vec6 x;
  x << after.position, after.velocity;
  const Vec6 x0 = x;
  if (meas_.size > 0 &&
      ekf_position_update(x, P_, meas_, vehicle_, logic_.transmitters(), poses, config_.thesis.range_variance, ws_)) {
    prop_.apply_correction(x.head<3>() - x0.head<3>(), x.tail<3>() - x0.tail<3>(), after.attitude);
    rep.ranges_used = meas_.size;
    rep.accepted = true;
    if (rep.status != UpdateStatus::Acquired) rep.status = UpdateStatus::Ok;
  } else {
    rep.ranges_rejected = res.received;
    rep.accepted = rep.attitude_updated;
    if (rep.status != UpdateStatus::Acquired)
      rep.status = meas_.size > 0 ? UpdateStatus::Rejected : UpdateStatus::NoMeasurements;
  }
  prop_.history().commit();
  return rep;
}

void ThesisFilter::initialize_covariance() {
  P_.setZero();
  P_.diagonal() << Vec3::Constant(config_.thesis.p0_position), Vec3::Constant(config_.thesis.p0_velocity);
}

}  // namespace spheres::estimation
