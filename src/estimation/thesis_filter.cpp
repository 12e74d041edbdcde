#include "spheres/estimation/thesis_filter.hpp"

#include "spheres/estimation/lost_estimate.hpp"

#include <algorithm>
#include <cmath>

namespace spheres::estimation {
namespace {

// Wall beacons with at least one valid time of flight in the frame.
int beacons_heard(const hal::TofFrame& frame) {
  int n = 0;
  for (int t = 0; t < hal::kBeacons; ++t) {
    bool any = false;
    for (int f = 0; f < hal::kFaces; ++f) any = any || frame.valid[static_cast<std::size_t>(t)][static_cast<std::size_t>(f)] != 0;
    n += any ? 1 : 0;
  }
  return n;
}

}  // namespace

ThesisFilter::ThesisFilter(const PadsConfig& config, const VehicleModel& vehicle, const Testbed& testbed, int)
    : config_(config),
      vehicle_(vehicle),
      testbed_(testbed),
      prop_(vehicle_, testbed_),
      logic_(config.logic, vehicle_, testbed_) {
  prop_.set_saturation_config(config_.saturation);
  initialize(State{}, 0);
}

void ThesisFilter::initialize(const State& s, hal::Micros t_us) {
  prop_.reset(s, t_us);
  initialize_covariance();
  acquired_ = !config_.acquire;
  attitude_suspect_ = false;
  reacquiring_ = false;
  unusable_in_a_row_ = 0;
  logic_.reset_jump_reference();
}

void ThesisFilter::lose() {
  unusable_in_a_row_ = 0;
  acquired_ = false;
  reacquiring_ = true;
  logic_.reset_jump_reference();
  prop_.hold(held_position(testbed_, prop_.state().position));
}

void ThesisFilter::propagate(const hal::ImuSample& imu) {
  const InertialPropagator::Step st = prop_.propagate(imu, Vec3::Zero(), Vec3::Zero());
  if (!st.ok) return;
  if (acquired_ && beyond_walls(testbed_, prop_.state().position)) lose();
  propagate_pv_covariance(P_, st.dt, config_.thesis.q_position, config_.thesis.q_velocity);  // Eq. 3.36
  // The propagated attitude now rests on a modelled rate: the next memoryless solution iterates
  // steps 8–10 instead of starting from it. (There is no attitude covariance to inflate: the
  // attitude is memoryless, and each accepted q-method solution replaces it.)
  if (st.saturated != 0) {
    attitude_suspect_ = true;
    // The modelled rate leaves the lever-arm terms of 3.2.1 uncertain: grow the velocity's 1σ by
    // that specific force's (fully correlated while saturated).
    const double sigma_v = std::sqrt(std::max(0.0, P_.bottomRightCorner<3, 3>().diagonal().maxCoeff()));
    const double s_a = st.specific_force_sigma * st.dt;
    P_.bottomRightCorner<3, 3>().diagonal().array() += 2.0 * sigma_v * s_a + s_a * s_a;
  }
}

UpdateReport ThesisFilter::update(const hal::TofFrame& frame) {
  const bool was_acquired = acquired_;
  UpdateReport rep = update_once(frame);
  if (rep.status == UpdateStatus::Acquired && reacquiring_) {
    ++reacquisitions_;
    reacquiring_ = false;
  }
  if (!was_acquired) return rep;
  if (rep.ranges_used > 0) {  // step 12 corrected the position
    unusable_in_a_row_ = 0;
    return rep;
  }
  // An update that heard too few beacons says nothing about the estimate (a blocked view, a gap).
  if (beacons_heard(frame) < 3) return rep;
  if (++unusable_in_a_row_ < config_.thesis.reacquire_after) return rep;
  // Re-acquisition: the estimate no longer explains what the beacons hear (step 6 drops the ranges
  // or step 7/12 rejects them, update after update). Restart from the memoryless fix of steps 1–10,
  // as the first acquisition does, with this frame.
  lose();
  UpdateReport again = update_once(frame);
  if (again.status == UpdateStatus::Acquired) {
    ++reacquisitions_;
    reacquiring_ = false;
  }
  return again;
}

UpdateReport ThesisFilter::update_once(const hal::TofFrame& frame) {
  UpdateReport rep;
  const MemorylessSolver::Result& res =
      logic_.run(frame, prop_.history(), acquired_, attitude_suspect_);  // steps 1–10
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
  fixes_.observe(res.rough.r, frame.flash_t_us);

  EpochPoses& poses = logic_.poses();
  const State before = prop_.state();
  if (!acquired_) {
    if (!res.attitude.ok) {
      rep.status = UpdateStatus::NotAcquired;
      return rep;
    }
    // Acquisition: position and attitude from the memoryless solution, covariance P(0). After a
    // loss the velocity estimate is as doubtful as the position was: it restarts from the last two
    // fixes (fix_velocity.hpp; at rest without them), its variance that of any speed step 7
    // allows (max_speed), so the next updates can correct it.
    const Vec3 dv = reacquiring_ ? Vec3(fixes_.velocity(frame.flash_t_us) - before.velocity) : Vec3::Zero();
    prop_.release();
    prop_.apply_correction(res.rough.r - before.position, dv, res.attitude.q);
    initialize_covariance();
    if (reacquiring_) {
      const double v2 = std::max(config_.thesis.p0_velocity, config_.logic.max_speed * config_.logic.max_speed);
      P_.bottomRightCorner<3, 3>().diagonal().setConstant(v2);
    }
    acquired_ = true;
    rep.status = UpdateStatus::Acquired;
    rep.attitude_updated = true;
  } else if (res.attitude.ok) {
    // Step 10's memoryless attitude replaces the propagated one (Section 3.3, 3.4).
    prop_.apply_correction(Vec3::Zero(), Vec3::Zero(), res.attitude.q);
    rep.attitude_updated = true;
  }
  if (rep.attitude_updated && !prop_.saturated()) attitude_suspect_ = false;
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
      ekf_position_update(x, P_, meas_, vehicle_, logic_.transmitters(), poses, config_.thesis.range_variance)) {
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
