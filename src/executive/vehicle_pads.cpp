// Vehicle, its PADS task (data-triggered): the estimator's propagation and global update, the
// thrusters' mean torque for Euler's equations, thruster fault detection.
#include "spheres/executive/vehicle.hpp"

#include <algorithm>
#include <optional>

namespace spheres::exec {

// PADS task (data-triggered). It owns the estimator: propagation and the global update run here,
// so the filter state has a single writer (the reference ran the update in the background
// process, racing the propagation in the PADS interrupt).

bool Vehicle::pads_has_work() const {
  return sys_.powered.load(std::memory_order_relaxed) &&
         (!imu_ring_.empty() || !tof_ring_.empty() || reinit_estimator_.load(std::memory_order_relaxed));
}

void Vehicle::pads_task(hal::Millis now) {
  if (reinit_estimator_.exchange(false)) {
    estimator_->initialize(setup_.initial_estimate, now * 1000);
    published_state_.store(estimator_->state());
    estimator_ready_.store(true, std::memory_order_release);
  }
  if (!estimator_ready_.load(std::memory_order_acquire)) return;
  acquired_.store(estimator_->acquired(), std::memory_order_release);
  // The torque the thrusters applied since the last PADS job (valve-open time per thruster over
  // the elapsed time): what Euler's equations need while a gyro is saturated.
  if (pads_torque_ms_ >= 0 && now > pads_torque_ms_) {
    Vec3 torque = Vec3::Zero();
    const double dt_ms = static_cast<double>(now - pads_torque_ms_);
    for (std::size_t j = 0; j < thruster_torque_.size(); ++j) {
      const std::int64_t total = thruster_open_ms_[j].load(std::memory_order_relaxed);
      torque += thruster_torque_[j] * (static_cast<double>(total - pads_seen_open_ms_[j]) / dt_ms);
      pads_seen_open_ms_[j] = total;
    }
    estimator_->set_commanded_torque(torque);
  } else {
    for (std::size_t j = 0; j < thruster_torque_.size(); ++j)
      pads_seen_open_ms_[j] = thruster_open_ms_[j].load(std::memory_order_relaxed);
  }
  pads_torque_ms_ = now;
  hal::ImuSample s;
  while (imu_ring_.pop(s)) {
    estimator_->propagate(s);
    if (estimator_->gyro_saturated()) gyro_saturated_samples_.fetch_add(1, std::memory_order_relaxed);
    fault_detector_.add_imu(s);
    if (fault_detector_.window_ready()) detect_thruster_fault();
  }
  gyro_saturated_.store(estimator_->gyro_saturated(), std::memory_order_relaxed);
  reacquisitions_.store(estimator_->reacquisitions(), std::memory_order_relaxed);
  hal::TofFrame& f = tof_in_;
  while (tof_ring_.pop(f)) {
    const std::uint8_t valid = peer_valid_.load(std::memory_order_acquire);
    for (int k = 1; k <= 3; ++k)
      if (k != sys_.id && ((valid >> k) & 1U)) estimator_->set_peer_state(k, peer_states_[static_cast<std::size_t>(k)].load());
    const estimation::UpdateReport r = estimator_->update(f);
    if (r.accepted) ++global_updates_;
    else ++global_rejected_;
  }
  published_state_.store(estimator_->state());
  lost_.store(estimator_->lost(), std::memory_order_relaxed);
  acquired_.store(estimator_->acquired(), std::memory_order_release);
}

// Closes a fault-detection window with each thruster's thrust time since the last one: valve-open
// time less the solenoid delay τ per opening (Eq. 2.3), from the propulsion task's counters.
void Vehicle::detect_thruster_fault() {
  std::array<double, kThrusterCount> thrust_s{};
  const VehicleModel& v = *setup_.model;
  const double tau_ms = v.solenoid_delay * 1e3;
  double open_total_s = 0.0;
  for (std::size_t j = 0; j < thrust_s.size(); ++j) {
    const std::int64_t open = thruster_open_ms_[j].load(std::memory_order_relaxed);
    open_total_s += static_cast<double>(open) * 1e-3;
    const std::int64_t openings = thruster_openings_[j].load(std::memory_order_relaxed);
    const double ms = static_cast<double>(open - fd_seen_open_ms_[j]) - tau_ms * static_cast<double>(openings - fd_seen_openings_[j]);
    thrust_s[j] = std::max(0.0, ms) * 1e-3;
    fd_seen_open_ms_[j] = open;
    fd_seen_openings_[j] = openings;
  }
  const std::optional<ThrusterFault> f = fault_detector_.end_window(thrust_s);
  fault_peak_.store(fault_detector_.peak_score(), std::memory_order_relaxed);
  // The propellant the valve-open time has used (thrustersUsed, B.2.4; mass flow thrust/(Isp g0)):
  // near an empty tank every thruster falls silent, which is no single thruster's fault.
  const double used_kg = open_total_s * v.thrust / (v.propellant.specific_impulse * 9.80665);
  const bool tank_low = used_kg > 0.95 * v.propellant.initial_mass;
  if (f && !tank_low && fault_thruster_.load(std::memory_order_relaxed) == 0) {
    fault_us_.store(f->detected_us, std::memory_order_relaxed);
    fault_thruster_.store(f->kind == ThrusterFaultKind::StuckOpen ? f->thruster : -f->thruster, std::memory_order_release);
  }
}

}  // namespace spheres::exec
