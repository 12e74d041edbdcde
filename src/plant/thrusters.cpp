#include "spheres/plant/thrusters.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace spheres::plant {
namespace {

constexpr double kG0 = 9.80665;
constexpr double kNever = -std::numeric_limits<double>::infinity();

// ∫_{t0}^{t1} clamp((t − a)/r, 0, 1) dt, for r ≥ 0.
double ramp_integral(double a, double r, double t0, double t1) {
  // Fully up over the step: exactly its length, so that a steady pulse pushes the same, bit for
  // bit, every step (the world's powered stretches compare the wrench).
  if (t0 >= a + std::max(r, 0.0)) return t1 - t0;
  auto F = [a, r](double t) {  // antiderivative, F(a) = 0
    if (t <= a) return 0.0;
    if (r <= 0.0) return t - a;
    if (t <= a + r) return 0.5 * (t - a) * (t - a) / r;
    return 0.5 * r + (t - a - r);
  };
  return F(t1) - F(t0);
}

}  // namespace

ThrusterBank::ThrusterBank(const VehicleModel& v, const HardwareModel& hardware,
                           const std::array<double, kThrusterCount>& scatter, std::vector<ThrusterFault> faults)
    : vehicle_(v), valve_fall_time_(hardware.valve_fall_time), faults_(std::move(faults)) {
  for (std::size_t j = 0; j < kThrusterCount; ++j) {
    phi_[j] = v.thrust * std::max(0.0, 1.0 + scatter[j]);
    opened_at_[j] = kNever;
    closed_at_[j] = kNever;
    weak_factor_[j] = 1.0;
  }
  mass_flow_per_newton_ = 1.0 / (v.propellant.specific_impulse * kG0);
  apply_faults(0.0);
}

void ThrusterBank::apply_faults(double t) {
  faults_applied_at_ = std::max(faults_applied_at_, t);
  std::uint16_t mask = commanded_;
  bool weakened = false;
  for (const ThrusterFault& f : faults_) {
    if (t < f.at) continue;
    const auto bit = static_cast<std::uint16_t>(1U << (f.thruster - 1));
    switch (f.type) {
      case FaultType::StuckOpen: mask = static_cast<std::uint16_t>(mask | bit); break;
      case FaultType::StuckClosed: mask = static_cast<std::uint16_t>(mask & ~bit); break;
      case FaultType::Weak: {
        double& w = weak_factor_[static_cast<std::size_t>(f.thruster - 1)];
        weakened = weakened || w != f.factor;
        w = f.factor;
        break;
      }
    }
  }
  if (propellant_remaining() <= 0.0) mask = 0;  // an empty tank pushes nothing
  if (mask != valves_ || weakened) steady_ = false;  // other thrusts from here: level integrals again
  for (int j = 0; j < kThrusterCount; ++j) {
    const bool was = (valves_ >> j) & 1U, now = (mask >> j) & 1U;
    const auto jj = static_cast<std::size_t>(j);
    if (now && !was) opened_at_[jj] = t;
    if (!now && was) {
      level_at_close_[jj] = level(j, t);
      closed_at_[jj] = t;
      last_close_ = std::max(last_close_, t);
    }
  }
  valves_ = mask;
}

void ThrusterBank::command(std::uint16_t open_mask, double t) {
  commanded_ = static_cast<std::uint16_t>(open_mask & 0x0FFF);
  apply_faults(t);
}

double ThrusterBank::rise_start(std::size_t j) const {
  // τ is the effective delay of Eq. 2.3: the force is half-way up at t_o + τ.
  return opened_at_[j] + std::max(0.0, vehicle_.solenoid_delay - 0.5 * vehicle_.rise_time);
}

double ThrusterBank::level(int j, double t) const {
  const auto jj = static_cast<std::size_t>(j);
  const bool open = (valves_ >> j) & 1U;
  if (open) {
    const double rise = vehicle_.rise_time;
    const double x = t - rise_start(jj);
    if (x <= 0.0) return 0.0;
    return rise > 0.0 ? std::min(1.0, x / rise) : 1.0;
  }
  const double fall = valve_fall_time_;
  const double x = t - closed_at_[jj];
  if (fall <= 0.0 || x >= fall) return 0.0;
  return level_at_close_[jj] * (1.0 - x / fall);
}

double ThrusterBank::level_integral(int j, double t0, double t1) const {
  const auto jj = static_cast<std::size_t>(j);
  if ((valves_ >> j) & 1U) return ramp_integral(rise_start(jj), vehicle_.rise_time, t0, t1);
  const double fall = valve_fall_time_;
  const double tc = closed_at_[jj];
  if (fall <= 0.0 || t0 >= tc + fall || level_at_close_[jj] <= 0.0) return 0.0;
  // level_at_close · (1 − clamp((t − tc)/fall, 0, 1)) over [t0, t1] with t0 ≥ tc.
  return level_at_close_[jj] * ((t1 - t0) - ramp_integral(tc, fall, t0, t1));
}

double ThrusterBank::quiet_until(double t) const {
  if (valves_ != 0) return t;
  // An empty tank pushes nothing (forces() returns at once); otherwise a closing valve's tail.
  const bool empty = propellant_remaining() <= 0.0;
  if (!empty && t < last_close_ + valve_fall_time_) return t;
  // apply_faults(t0) recomputes the valves from the command and the faults acting by t0: with
  // the ones it has already applied it changes nothing; a later one may (stuck open) and ends
  // the span at its time.
  return empty ? std::numeric_limits<double>::infinity() : next_fault();
}

double ThrusterBank::next_fault() const {
  double until = std::numeric_limits<double>::infinity();
  for (const ThrusterFault& f : faults_)
    if (f.at > faults_applied_at_) until = std::fmin(until, f.at);
  return until;
}

bool ThrusterBank::fully_up(double t) const {
  if (steady_) return true;  // set by a forces() at or before t, nothing applied since
  for (int j = 0; j < kThrusterCount; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    if ((valves_ >> j) & 1U) {
      if (t < rise_start(jj) + std::max(vehicle_.rise_time, 0.0)) return false;  // still rising
    } else if (valve_fall_time_ > 0.0 && level_at_close_[jj] > 0.0 && t < closed_at_[jj] + valve_fall_time_) {
      return false;  // a closed valve's thrust still falling
    }
  }
  return true;
}

double ThrusterBank::steady_until(double t) const {
  if (valves_ == 0 || propellant_remaining() <= 0.0 || !fully_up(t)) return t;
  return next_fault();  // as quiet_until: a fault not yet applied changes the valves at its time
}

bool ThrusterBank::forces(double t0, double t1, std::array<double, kThrusterCount>& out) {
  if (propellant_remaining() <= 0.0) {  // an empty tank: nothing flows, not even a closing valve's tail
    if (valves_ != 0) apply_faults(t0);
    out.fill(0.0);
    return false;
  }
  if (!faults_.empty()) apply_faults(t0);
  if (valves_ == 0 && t0 >= last_close_ + valve_fall_time_) {  // every valve closed and its thrust gone
    out.fill(0.0);
    return false;
  }
  const double dt = t1 - t0;
  double total = 0.0;
  repeated_ = steady_;
  if (steady_) {  // the same thrusts as the last step's (steady_ above)
    out = steady_out_;
    total = steady_total_;
    for (int j = 0; j < kThrusterCount; ++j)
      if ((valves_ >> j) & 1U) open_seconds_[static_cast<std::size_t>(j)] += dt;
  } else {
    for (int j = 0; j < kThrusterCount; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      const bool open = (valves_ >> j) & 1U;
      if (!open && t0 >= closed_at_[jj] + valve_fall_time_) {  // idle: nothing to integrate
        out[jj] = 0.0;
        continue;
      }
      if (open) open_seconds_[jj] += dt;
      const double f = phi_[jj] * weak_factor_[jj] * (level_integral(j, t0, t1) / dt);  // a full level: exactly φ·weak
      out[jj] = f;
      total += f;
    }
    if (valves_ != 0 && fully_up(t0)) {  // from here on every step gives these, until apply_faults
      steady_ = true;
      steady_out_ = out;
      steady_total_ = total;
    }
  }
  // The propellant this step needs; in the step the tank runs dry, the forces get the fraction of
  // it that is left (∫F dt = Isp g0 Δm, 2.1.1), so no impulse comes from propellant not there.
  const double need = total * dt * mass_flow_per_newton_, left = propellant_remaining();
  const bool runs_dry = need >= left && total > 0.0;
  const double scale = runs_dry ? left / need : 1.0;
  if (runs_dry) repeated_ = false;  // scaled: not the last step's
  for (std::size_t jj = 0; jj < out.size(); ++jj) {
    out[jj] *= scale;
    impulse_[jj] += out[jj] * dt;
  }
  propellant_used_ = runs_dry ? vehicle_.propellant.initial_mass : propellant_used_ + need;
  // The tank ran dry in this step: from now on no valve opens and none counts as firing (a pulse
  // in progress ends here; apply_faults keeps every later command closed).
  if (runs_dry && empty_at_ < 0.0) {
    empty_at_ = t1;
    apply_faults(t1);
  }
  return true;
}

std::int64_t ThrusterBank::repeated_steps(std::int64_t first, double step, std::int64_t n, double since,
                                          double every) const {
  // forces()'s own sums, step by step: the need of each step and the tank after it.
  double used = propellant_used_;
  for (std::int64_t k = 0; k < n; ++k) {
    const double t0 = static_cast<double>(first + k) * step;
    const double need = steady_total_ * ((t0 + step) - t0) * mass_flow_per_newton_;
    if (need >= vehicle_.propellant.initial_mass - used && steady_total_ > 0.0) return k;  // runs dry in it
    used += need;
    if (used - since > every || !(vehicle_.propellant.initial_mass - used > 0.0)) return k;
  }
  return n;
}

void ThrusterBank::coast_step(double t0, double t1) {
  if (propellant_remaining() <= 0.0) return;  // forces(): nothing flows (every valve closed by then)
  if (!faults_.empty()) faults_applied_at_ = std::max(faults_applied_at_, t0);  // apply_faults(t0): nothing new acts
  if (valves_ == 0) return;  // idle: forces() returns false
  const double dt = t1 - t0;
  repeated_ = true;
  for (int j = 0; j < kThrusterCount; ++j)
    if ((valves_ >> j) & 1U) open_seconds_[static_cast<std::size_t>(j)] += dt;
  for (std::size_t jj = 0; jj < steady_out_.size(); ++jj) impulse_[jj] += steady_out_[jj] * dt;
  propellant_used_ += steady_total_ * dt * mass_flow_per_newton_;
}

void ThrusterBank::replace_tank(double t) {
  propellant_used_ = 0.0;
  empty_at_ = -1.0;
  apply_faults(t);  // the command and the faults acting by t, now that there is propellant
}

double ThrusterBank::total_valve_open_seconds() const {
  double s = 0.0;
  for (double x : open_seconds_) s += x;
  return s;
}

double ThrusterBank::propellant_remaining() const { return vehicle_.propellant.initial_mass - propellant_used_; }

MassProperties ThrusterBank::mass_properties() const { return spheres::mass_properties(vehicle_, propellant_remaining()); }

double ThrusterBank::mass() const { return vehicle_.mass - propellant_used_; }

Vec3 ThrusterBank::center_of_mass() const { return mass_properties().center_of_mass; }

Mat3 ThrusterBank::inertia() const { return mass_properties().inertia; }

}  // namespace spheres::plant
