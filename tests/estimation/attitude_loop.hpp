// Test equipment for the gyro-saturation tests: one sphere of the plant flown in
// attitude with its estimator in the loop, at the estimation level (no executive, no SCI).
//
// Every control period (10 Hz, as the shipped tables) a torque is chosen — open loop from a
// schedule, or closed loop by the non-linear PD law of 4.3.3 on the *estimate*,
// τ = kp·θ·n − kd·ω̂ (control_attitude_nlpd's law, target rate 0) — and handed to the estimator
// with set_commanded_torque() as the executive's PADS task will. The thrusters realise it by pure
// couples: about each body axis the two thrusters whose moments (p_j − c) × d_j point along ±that
// axis and whose forces cancel (flight geometry, Table 2.3: x 5/12 and 6/11, y 1/8 and 2/7,
// z 3/10 and 4/9), on for the fraction |τ_i|/τ_max,i of the period plus the solenoid delay
// (Eq. 2.4), held open across periods when saturated (no new delay), a 15 ms minimum pulse.
// The estimator propagates with every IMU sample and updates after every flash; the estimate's
// attitude error against the plant's truth is recorded at each IMU sample.
#pragma once

#include <array>
#include <cmath>
#include <functional>
#include <vector>

#include "spheres/estimation/estimator.hpp"
#include "spheres/plant/plant.hpp"

namespace spheres::test {

struct LoopSample {
  double t = 0.0;
  double attitude_error = 0.0;  ///< [rad], estimate vs truth
  double true_rate = 0.0;       ///< |ω| of the truth [rad/s]
  bool saturated_flag = false;  ///< the sample's gyro_saturated bits
  bool estimator_saturated = false;
  Vec3 rate_error = Vec3::Zero();  ///< estimate − truth, body [rad/s]
};

class AttitudeLoop : public hal::HardwareListener {
 public:
  AttitudeLoop(plant::Plant& p, estimation::Estimator& est, int id = 1)
      : p_(p), est_(est), id_(id), v_(p.scenario().spheres[static_cast<std::size_t>(id - 1)].vehicle) {
    for (int axis = 0; axis < 3; ++axis) {
      for (int j = 1; j <= kThrusterCount; ++j) {
        const Thruster& th = v_.thruster(j);
        const Vec3 m = (th.position - v_.center_of_mass).cross(th.direction) * v_.thrust;
        if (m[axis] > 1e-9) plus_[static_cast<std::size_t>(axis)] |= static_cast<std::uint16_t>(1U << (j - 1));
        if (m[axis] < -1e-9) minus_[static_cast<std::size_t>(axis)] |= static_cast<std::uint16_t>(1U << (j - 1));
        if (m[axis] > 0.0) max_torque_[axis] += m[axis];
      }
    }
    p_.hardware(id_).set_listener(this);
  }
  ~AttitudeLoop() override { p_.hardware(id_).set_listener(nullptr); }

  double kp = 0.03, kd = 0.06;   ///< the shipped gains (config/tests/example1_waypoints.yaml)
  double control_hz = 10.0;
  int min_pulse_ms = 15;
  bool closed_loop = false;
  Quaternion target;             ///< closed loop: the attitude to reach
  std::function<Vec3(double t)> open_loop;  ///< open loop: body torque request at time t [N m]
  bool tell_estimator = true;    ///< hand the torque to set_commanded_torque()
  double told_scale = 1.0;       ///< the estimator is told this multiple of the torque (model error)
  double flash_hz = 1.0;

  /// Largest pure torque about each body axis (two thrusters of one couple fully on) [N m].
  const Vec3& max_torque() const { return max_torque_; }

  void run(double seconds) {
    const auto steps = static_cast<long>(std::llround(seconds * 1000.0));
    const long every = static_cast<long>(std::llround(1000.0 / flash_hz));
    const long period = static_cast<long>(std::llround(1000.0 / control_hz));
    for (long k = 0; k < steps; ++k) {
      const long tick = p_.tick();
      if (tick % every == 0) p_.hardware(id_).request_ir_flash();
      if (tick % period == 0) control(tick, static_cast<int>(period));
      p_.step();
    }
  }

  void on_imu(const hal::ImuSample& s) override {
    est_.propagate(s);
    const plant::BodyState& truth = p_.truth(id_);
    LoopSample ls;
    ls.t = static_cast<double>(s.t_us) * 1e-6;
    ls.attitude_error = rotation_angle(attitude_error(truth.attitude, est_.state().attitude));
    ls.true_rate = truth.rate.norm();
    ls.saturated_flag = s.gyro_saturated != 0;
    ls.estimator_saturated = est_.gyro_saturated();
    ls.rate_error = est_.state().rate - truth.rate;
    samples.push_back(ls);
  }
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame& f) override {
    reports.push_back(est_.update(f));
    update_times.push_back(static_cast<double>(p_.tick()) * 1e-3);
  }
  void on_radio(const hal::RadioPacket&) override {}

  std::vector<LoopSample> samples;
  std::vector<estimation::UpdateReport> reports;
  std::vector<double> update_times;  ///< [s] plant time each update() ran

 private:
  Vec3 request(double t) const {
    if (!closed_loop) return open_loop ? open_loop(t) : Vec3::Zero();
    // 4.3.3: θ n of q_e = q_d * q̂⁻¹ (the shorter way), rate error 0 − ω̂.
    const State& e = est_.state();
    Quaternion qe = attitude_error(target, e.attitude);
    Vec4 v = qe.v;
    if (v[3] < 0.0) v = -v;
    const double s = v.head<3>().norm();
    const Vec3 rot = s > 1e-15 ? Vec3((2.0 * std::atan2(s, v[3]) / s) * v.head<3>()) : Vec3::Zero();
    return kp * rot - kd * e.rate;
  }

  void control(long tick, int period_ms) {
    const double t = static_cast<double>(tick) * 1e-3;
    const Vec3 tau = request(t);
    if (tell_estimator) est_.set_commanded_torque(told_scale * tau);
    const int delay_ms = static_cast<int>(std::lround(v_.solenoid_delay * 1000.0));
    std::array<int, kThrusterCount> on{};
    std::uint16_t held = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const double u = std::min(1.0, std::fabs(tau[axis]) / max_torque_[axis]);
      const std::uint16_t set = tau[axis] >= 0.0 ? plus_[static_cast<std::size_t>(axis)] : minus_[static_cast<std::size_t>(axis)];
      const bool was_open = (last_full_ & set) == set && set != 0;
      int ms = static_cast<int>(std::lround(u * period_ms)) + (was_open ? 0 : delay_ms);
      if (u >= 1.0 || ms >= period_ms) ms = period_ms;
      if (ms < min_pulse_ms) ms = 0;
      for (int j = 0; j < kThrusterCount; ++j)
        if ((set >> j) & 1U) on[static_cast<std::size_t>(j)] = ms;
      if (ms >= period_ms) held |= set;
    }
    last_full_ = held;
    // Open every firing thruster now; close each at its on-time.
    std::uint16_t mask = 0;
    for (int j = 0; j < kThrusterCount; ++j)
      if (on[static_cast<std::size_t>(j)] > 0) mask |= static_cast<std::uint16_t>(1U << j);
    p_.hardware(id_).set_valves({tick, mask});
    for (int ms = 1; ms < period_ms; ++ms) {
      std::uint16_t next = mask;
      for (int j = 0; j < kThrusterCount; ++j)
        if (on[static_cast<std::size_t>(j)] == ms) next &= static_cast<std::uint16_t>(~(1U << j));
      if (next != mask) {
        mask = next;
        p_.hardware(id_).set_valves({tick + ms, mask});
      }
    }
  }

  plant::Plant& p_;
  estimation::Estimator& est_;
  int id_;
  VehicleModel v_;
  std::array<std::uint16_t, 3> plus_{}, minus_{};
  Vec3 max_torque_ = Vec3::Zero();
  std::uint16_t last_full_ = 0;
};

/// Largest attitude error over t ∈ [t0, t1].
inline double peak_attitude_error(const std::vector<LoopSample>& s, double t0, double t1) {
  double worst = 0.0;
  for (const LoopSample& x : s)
    if (x.t >= t0 && x.t <= t1) worst = std::max(worst, x.attitude_error);
  return worst;
}

}  // namespace spheres::test
