#include "spheres/executive/vehicle.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>

#include "spheres/executive/realtime_scheduler.hpp"
#include "spheres/gnc/thruster_mixing.hpp"

namespace spheres::exec {
namespace {

constexpr std::int64_t kNextIrLeadMs = 20;  // tstampNextIR goes out this long before the flash

FaultDetectorConfig fault_config(const Testbed& tb) {
  FaultDetectorConfig c;
  c.planar = tb.gravity == GravityMode::Lab;
  if (c.planar) {
    c.extra_mass = tb.table.carriage_mass;
    c.extra_inertia_z = tb.table.carriage_inertia_z;
  }
  return c;
}

}  // namespace

Vehicle::Vehicle(const VehicleSetup& setup, hal::Hardware& hardware, ManeuverProgram& program)
    : setup_(setup),
      hw_(hardware),
      program_(program),
      estimator_(estimation::make_estimator(setup.pads, *setup.model, *setup.testbed, setup.id)),
      fault_detector_(*setup.model, fault_config(*setup.testbed)) {
  sys_.id = setup.id;
  sys_.pads_master = setup.pads_master;
  ctrl_.control_frequency = setup.control_frequency;
  control_frequency_.store(setup.control_frequency);
  ctrl_.shared.participants = setup.participants;
  published_state_.store(setup.initial_estimate);
  const Effectiveness e = gnc::effectiveness(*setup.model, setup.model->thrust, setup.model->center_of_mass);
  for (int j = 0; j < hal::kThrusters; ++j) thruster_torque_[static_cast<std::size_t>(j)] = e.col(j).tail<3>();
  hw_.set_listener(this);
}

Vehicle::~Vehicle() { hw_.set_listener(nullptr); }

double Vehicle::spheres_time() const {
  return static_cast<double>(hw_.now_ms() + sys_.spheres_time_offset_ms.load()) * 1e-3;
}

// ---------------------------------------------------------------------------------------------
// Hardware listener: runs on the hardware's thread; only pushes into rings.

// Every sensor stamp passes the sensor clock watch first (sensor_clock.hpp), powered or not, so a
// jump of the stamping clock is taken out before PADS sees a sample.
void Vehicle::on_imu(const hal::ImuSample& s) {
  hal::ImuSample c = s;
  c.t_us = sensor_clock_.imu(s.t_us, hw_.now_us());
  if (!sys_.powered.load(std::memory_order_relaxed)) return;
  if (!imu_ring_.push(c)) imu_dropped_.fetch_add(1, std::memory_order_relaxed);
  if (pads_wakeup_) pads_wakeup_->post();
}

void Vehicle::on_tof(const hal::TofFrame& f) {
  if (!sys_.powered.load(std::memory_order_relaxed)) return;
  // A frame ends at most the last slot and a flight time after its flash (Fig. 3-2): 1 s is ample.
  hal::TofFrame& c = tof_scratch_;
  c = f;
  if (!sensor_clock_.other(f.flash_t_us, hw_.now_us(), 1000000, c.flash_t_us)) return;
  if (!tof_ring_.push(c)) tof_dropped_.fetch_add(1, std::memory_order_relaxed);
  if (pads_wakeup_) pads_wakeup_->post();
}

void Vehicle::on_ir(const hal::IrEvent& e) {
  hal::Micros t_us = 0;
  if (!sensor_clock_.other(e.t_us, hw_.now_us(), 1000000, t_us)) return;
  // B.2.3: on the IR flash every sphere sets spheresTime to the announced tstampNextIR.
  const std::int64_t announced = sys_.tstamp_next_ir_ms.exchange(-1);
  if (announced >= 0) sys_.spheres_time_offset_ms.store(announced - t_us / 1000);
}

void Vehicle::on_radio(const hal::RadioPacket& p) {
  if (!rx_ring_.push(p)) dropped_rx_.fetch_add(1, std::memory_order_relaxed);  // heard even when off: PowerOn comes this way
}

// ---------------------------------------------------------------------------------------------
// Propulsion task (1 kHz, highest priority).

void Vehicle::propulsion_task(hal::Millis now) {
  if (prop_command_.version() != prop_command_version_) {
    const PropulsionCommand cmd = prop_command_.load(prop_command_version_);
    if (cmd.seq != prop_seen_seq_) {
      prop_seen_seq_ = cmd.seq;
      prop_.command(cmd.on_ms, cmd.start_ms);
    }
  }
  // 4.2.4 rule 2: leaving the test volume disables the thrusters, within this very tick.
  if (published_state_.version() != prop_state_version_)
    prop_state_outside_ = outside_volume(published_state_.load(prop_state_version_));
  if (prop_state_outside_ && sys_.powered.load(std::memory_order_relaxed) && acquired_.load(std::memory_order_acquire))
    left_volume_.store(true, std::memory_order_release);
  const bool enabled = propulsion_enabled(left_volume_.load());
  if (enabled != prop_.enabled()) prop_.set_enabled(enabled);
  prop_.tick(now);
  // Most ticks of a flight have every valve closed, before and after, with closed valves already
  // sent: nothing was charged, nothing opened, nothing to send.
  if (prop_.mask() == 0 && prop_last_mask_ == 0 && sent_valves_.open_mask == 0 && prop_.stats().ticks != 1) return;
  const std::array<int, hal::kThrusters> used = prop_.take_used();  // open ms charged by this tick
  for (std::size_t j = 0; j < used.size(); ++j)
    if (used[j] != 0) thruster_open_ms_[j].fetch_add(used[j], std::memory_order_relaxed);
  const std::uint16_t mask = prop_.mask();
  const auto opened = static_cast<std::uint16_t>(mask & ~prop_last_mask_);
  prop_last_mask_ = mask;
  for (std::size_t j = 0; j < used.size(); ++j)
    if ((opened >> j) & 1U) thruster_openings_[j].fetch_add(1, std::memory_order_relaxed);
  const hal::ValveCommand vc = valve_command(prop_, now);
  if (valve_command_changes(vc, sent_valves_) || prop_.stats().ticks == 1) {  // every change, at its tick
    hw_.set_valves(vc);
    sent_valves_ = vc;
  }
}

// The valve states of this tick with each open valve's close timer (ValveCommand::open_for_ms):
// the driver ends the pulse on time by itself if a later tick runs late (issue 12).
hal::ValveCommand Vehicle::valve_command(const Propulsion& prop, hal::Millis now) {
  hal::ValveCommand c{now, prop.mask(), {}};
  for (int j = 0; j < hal::kThrusters; ++j)
    if ((c.open_mask >> j) & 1U) c.open_for_ms[static_cast<std::size_t>(j)] = prop.remaining()[static_cast<std::size_t>(j)];
  return c;
}

// A command goes out when the valve states change or an open valve's close time moves (a new
// on-time taken while it was open); a tick that only counts down sends nothing.
bool Vehicle::valve_command_changes(const hal::ValveCommand& next, const hal::ValveCommand& sent) {
  if (next.open_mask != sent.open_mask) return true;
  for (std::size_t j = 0; j < next.open_for_ms.size(); ++j)
    if (((next.open_mask >> j) & 1U) && next.at_ms + next.open_for_ms[j] != sent.at_ms + sent.open_for_ms[j]) return true;
  return false;
}

// "Leaving" = the estimated centre is less than a shell radius from a wall (the shell would touch
// it); on the lab table only x and y count.
bool Vehicle::outside_volume(const State& est) const {
  const Testbed& tb = *setup_.testbed;
  const double margin = 0.5 * setup_.model->shell_diameter - 1e-3;
  Vec3 p = est.position;
  if (tb.gravity == GravityMode::Lab) p.z() = 0.5 * (tb.volume_min.z() + tb.volume_max.z());
  return !tb.inside(p, margin);
}

bool Vehicle::propulsion_enabled(bool left_volume) const {
  return sys_.powered.load() && thrusters_enabled_.load() && !left_volume;
}

// ---------------------------------------------------------------------------------------------
// Look-ahead (HIL lockstep). Both mirror the tasks above and below; the lockstep link checks every
// command against what was foreseen and counts a difference (a broken promise), so a change to a
// task that these do not follow shows at once in the HIL tests.

std::size_t Vehicle::preview_valves(hal::Millis now, hal::Millis until, hal::ValveCommand* out, std::size_t capacity,
                                    hal::Millis& last_open_ms) const {
  last_open_ms = now;
  Propulsion prop = prop_;  // a copy: the same state machine over the same command
  const PropulsionCommand cmd = prop_command_.load();
  bool seen = cmd.seq == prop_seen_seq_;
  bool left = left_volume_.load();
  // The estimate stays what it is until PADS runs again, which only a sensor event makes it do.
  if (sys_.powered.load() && acquired_.load() && outside_volume(published_state_.load())) left = true;
  const bool enabled = propulsion_enabled(left);
  hal::ValveCommand sent = sent_valves_;
  std::size_t n = 0;
  for (hal::Millis t = now + 1; t < until && n < capacity; ++t) {
    if (!seen) {
      seen = true;
      prop.command(cmd.on_ms, cmd.start_ms);
    }
    if (enabled != prop.enabled()) prop.set_enabled(enabled);
    const std::uint16_t mask = prop.tick(t);
    (void)prop.take_used();
    if (mask != 0) last_open_ms = t;
    const hal::ValveCommand vc = valve_command(prop, t);
    if (valve_command_changes(vc, sent) || prop.stats().ticks == 1) {
      out[n++] = vc;
      sent = vc;
    }
  }
  return n;
}

hal::Millis Vehicle::next_unforeseen_ms(hal::Millis now, hal::Millis next_control_ms) const {
  const auto bg = static_cast<hal::Millis>(kPriorityTable[static_cast<std::size_t>(TaskId::Background)].period_ms);
  const auto background_at_or_after = [bg](hal::Millis t) { return (t + bg - 1) / bg * bg; };
  hal::Millis next = std::max(next_control_ms, now + 1);
  // Queued radio traffic: the next background job sends it, or acts on what arrived (power off).
  if (!tx_ring_.empty() || !rx_ring_.empty()) next = std::min(next, background_at_or_after(now + 1));
  if (sys_.pads_master && sys_.powered.load() && setup_.global_period > 0.0) {
    hal::Millis due = now + 1;  // the schedule starts at the next background job
    if (next_flash_ms_ >= 0) due = next_ir_sent_ ? next_flash_ms_ : next_flash_ms_ - kNextIrLeadMs;
    next = std::min(next, background_at_or_after(std::max(due, now + 1)));
  }
  return next;
}

// ---------------------------------------------------------------------------------------------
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
  hal::TofFrame f;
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

// ---------------------------------------------------------------------------------------------
// Control task: housekeeping (B.3.6, Fig. 4-5) around the maneuver's module sequence.

void Vehicle::command_thrusters(const std::array<int, hal::kThrusters>& on, hal::Millis) {
  // The on-times count from the first propulsion tick after the millisecond they are handed
  // over in (propulsion.hpp): a control job that ran late still gets its whole pulse.
  PropulsionCommand c;
  c.on_ms = on;
  c.start_ms = hw_.now_ms() + 1;
  last_command_ms_ = c.start_ms;
  c.seq = prop_seq_.fetch_add(1) + 1;
  prop_command_.store(c);
}

void Vehicle::start_maneuver(int maneuver) {
  ctrl_.maneuver = maneuver;
  ctrl_.maneuver_time = 0.0;
  sci::begin_maneuver(ctrl_.shared, maneuver);
  program_.start(ctrl_.test, maneuver);
  ++maneuvers_run_;
}

void Vehicle::start_special(ManeuverProgram::Special which) {
  ctrl_.maneuver_time = 0.0;
  program_.start_special(which);
}

// The entry actions of each phase; which phase an event leads to is housekeeping_next()'s alone.
void Vehicle::apply(HousekeepingEvent e, hal::Millis now) {
  const std::optional<Phase> to = housekeeping_next(ctrl_.phase, e);
  if (!to) return;
  const Phase from = ctrl_.phase;
  ctrl_.phase = *to;
  switch (*to) {
    case Phase::Off: break;  // the background task has switched the thrusters off
    case Phase::Idle:
      if (controlling(from)) stop_control(now);
      break;
    case Phase::StationKeeping:  // 4.2.4 rule 1: where the sphere is now
      ctrl_.test = 0;
      ctrl_.maneuver = 0;
      thrusters_enabled_.store(true);
      start_special(ManeuverProgram::Special::StationKeep);
      break;
    case Phase::Test:  // ctrl_.test is the test begun (handle_event)
      thrusters_enabled_.store(true);
      ctrl_.test_time = 0.0;
      start_maneuver(1);
      break;
    case Phase::NullingVelocity: finish_test(); break;
  }
}

void Vehicle::stop_control(hal::Millis now) {
  // Out of any test or maneuver: no stale numbers or frozen clocks in the rows that follow.
  ctrl_.test = 0;
  ctrl_.maneuver = 0;
  ctrl_.test_time = 0.0;
  ctrl_.maneuver_time = 0.0;
  thrusters_enabled_.store(false);
  ctrl_.out.on_times_ms.fill(0);
  ctrl_.out.control.setZero();
  command_thrusters({}, now);
}

void Vehicle::finish_test() {
  // 4.2.4 rule 3: notify the laptop, null residual velocity, then disable the thrusters.
  Message m;
  m.type = MsgType::TestDone;
  m.stamp_ms = static_cast<std::int32_t>(std::lround(spheres_time() * 1000.0));
  send(hal::Channel::STL, hal::kGroundMask, m);
  ++tests_completed_;
  last_test_target_ = ctrl_.out.target.to_array();
  start_special(ManeuverProgram::Special::NullVelocity);
}

void Vehicle::handle_event(const ControlEvent& e, hal::Millis now) {
  if (!e.is_ground) {
    sci::receive(e.sci, e.from, ctrl_.shared);
    return;
  }
  switch (e.cmd) {
    case sci::GroundCommandType::PowerOn:
    case sci::GroundCommandType::PowerOff: break;  // handled by the background task
    case sci::GroundCommandType::Enable:
      aborted_.store(false);
      left_volume_.store(false);
      apply(HousekeepingEvent::Enable, now);
      break;
    case sci::GroundCommandType::BeginTest:
      if (program_.maneuver_count(e.test) == 0) break;  // not a test of this sphere
      ctrl_.test = e.test;
      ctrl_.shared.commanded = {};
      ctrl_.shared.forced = {};
      apply(HousekeepingEvent::BeginTest, now);
      break;
    case sci::GroundCommandType::Abort:  // thrusters off, drift; state determination goes on
      aborted_.store(true);
      apply(HousekeepingEvent::Abort, now);
      break;
  }
}

void Vehicle::run_step(hal::Millis now, const State& est) {
  sci::ControlOutputs& out = ctrl_.out;
  out.terminate = false;
  out.next_maneuver = sci::kNextManeuver;
  out.control_frequency.reset();
  out.consumed_command = false;
  out.outbox.clear();
  out.on_times_ms.fill(0);
  const double period = 1.0 / ctrl_.control_frequency;
  const sci::ControlInputs in{sys_.id, ctrl_.test, ctrl_.maneuver, ctrl_.test_time, ctrl_.maneuver_time, period,
                              est, ctrl_.shared, *setup_.model, 0, spheres_time()};
  program_.step(in, out);
  if (profile_) {  // the mixer modules' time of this step leaves the Control part
    std::int64_t& mixing = module_times_[static_cast<std::size_t>(sci::ModuleKind::Mixer)];
    profile_->move(ProfilePart::Control, ProfilePart::Mixing, mixing);
    mixing = 0;
  }
  if (ctrl_.phase == Phase::Test) sci::after_step(out, sys_.id, ctrl_.maneuver, ctrl_.shared);
  for (const sci::SciMessage& m : out.outbox)
    send(hal::Channel::STS, m.to_mask, from_sci(m, static_cast<std::int32_t>(std::lround(spheres_time() * 1000.0))));
  if (out.control_frequency) {
    ctrl_.control_frequency = std::clamp(*out.control_frequency, sci::kMinControlFrequency, sci::kMaxControlFrequency);
    control_frequency_.store(ctrl_.control_frequency);
  }
  // A lost estimate (lost_estimate.hpp) is no ground to fire on: the module runs, the thrusters
  // hold until PADS acquires again.
  if (lost_.load(std::memory_order_relaxed)) {
    out.on_times_ms.fill(0);
    lost_control_jobs_.fetch_add(1, std::memory_order_relaxed);
  }
  command_thrusters(out.on_times_ms, now);
  timed_telemetry(now, est);

  switch (ctrl_.phase) {
    case Phase::StationKeeping:  // runs until told otherwise
      ctrl_.maneuver_time += period;
      return;
    case Phase::NullingVelocity:  // terminate_hold_vel or its timeout ends it
      ctrl_.maneuver_time += period;
      ctrl_.test_time += period;
      if (out.terminate) {
        velocity_nulled_ = true;
        apply(HousekeepingEvent::VelocityNulled, now);
      }
      return;
    case Phase::Test: break;
    case Phase::Off:
    case Phase::Idle: return;  // not reached: run_step runs while controlling
  }
  if (out.terminate) {
    int next = ctrl_.maneuver + 1;
    if (ctrl_.shared.forced.valid && !ctrl_.shared.forced.terminate_now) {  // force_next: preference
      next = ctrl_.shared.forced.maneuver == sci::kNextManeuver ? ctrl_.maneuver + 1 : ctrl_.shared.forced.maneuver;
      ctrl_.shared.forced.valid = false;
    } else if (out.next_maneuver == sci::kTestDone) {
      next = 0;
    } else if (out.next_maneuver > 0) {
      next = out.next_maneuver;
    }
    ctrl_.test_time += period;
    if (next <= 0 || next > program_.maneuver_count(ctrl_.test)) apply(HousekeepingEvent::SequenceFinished, now);
    else start_maneuver(next);
    return;
  }
  ctrl_.maneuver_time += period;
  ctrl_.test_time += period;
}

void Vehicle::control_task(hal::Millis now) {
  if (!sys_.powered.load()) {
    apply(HousekeepingEvent::PowerOff, now);
    return;
  }
  if (const std::uint32_t epoch = power_epoch_.load(); epoch != seen_power_epoch_) {  // just powered on
    seen_power_epoch_ = epoch;
    ctrl_ = CtrlData{};
    ctrl_.shared.participants = setup_.participants;
    ctrl_.control_frequency = setup_.control_frequency;
    control_frequency_.store(setup_.control_frequency);
    left_volume_.store(false);
    aborted_.store(false);
    apply(HousekeepingEvent::PowerOn, now);
  }
  ControlEvent e;
  while (control_events_.pop(e)) handle_event(e, now);
  const State est = published_state_.load();
  if (left_volume_.load()) apply(HousekeepingEvent::LeftVolume, now);
  // A confirmed thruster fault ends the test as an abort does: thrusters off, drift, PADS goes on.
  if (!fault_handled_ && fault_thruster_.load(std::memory_order_acquire) != 0) {
    fault_handled_ = true;
    aborted_.store(true);
    apply(HousekeepingEvent::ThrusterFault, now);
  }
  if (!controlling(ctrl_.phase)) {
    timed_telemetry(now, est);
    publish_status(est);
    return;
  }
  // Forced maneuver from another sphere (force_terminate), B.3.6.
  sci::SphereShared& sh = ctrl_.shared;
  if (ctrl_.phase == Phase::Test && sh.forced.valid && sh.forced.terminate_now &&
      ctrl_.test_time + 1e-9 >= sh.forced.at_test_time) {
    const int m = sh.forced.maneuver == sci::kNextManeuver ? ctrl_.maneuver + 1 : sh.forced.maneuver;
    sh.forced.valid = false;
    if (m > program_.maneuver_count(ctrl_.test)) apply(HousekeepingEvent::SequenceFinished, now);
    else start_maneuver(m);
  }
  run_step(now, est);
  publish_status(est);
}

void Vehicle::publish_status(const State& est) {
  VehicleStatus st;
  st.phase = ctrl_.phase;
  st.test = ctrl_.test;
  st.maneuver = ctrl_.maneuver;
  st.position_error = (ctrl_.out.target.position - est.position).norm();
  st.target_position = {ctrl_.out.target.position.x(), ctrl_.out.target.position.y(), ctrl_.out.target.position.z()};
  st.tests_completed = tests_completed_;
  st.maneuvers_run = maneuvers_run_;
  st.velocity_nulled = velocity_nulled_;
  st.acquired = acquired_.load();
  st.last_test_target = last_test_target_;
  status_.store(st);
}

void Vehicle::push_telemetry(hal::Millis now, const State& est) {
  RecordSource src;
  src.time = spheres_time();
  src.command_ms = last_command_ms_;
  src.onboard_ms = now;
  src.test_time = ctrl_.test_time;
  src.maneuver_time = ctrl_.maneuver_time;
  src.sphere = sys_.id;
  src.test = ctrl_.test;
  src.maneuver = ctrl_.maneuver;
  src.phase = ctrl_.phase;
  src.thrusters_enabled = prop_.enabled();
  src.left_volume = left_volume_.load();
  src.aborted = aborted_.load();
  src.global_fix = acquired_.load();
  src.gyro_saturated = gyro_saturated_.load(std::memory_order_relaxed);
  src.reacquisitions = reacquisitions_.load(std::memory_order_relaxed);
  for (std::size_t k = 0; k < src.overruns.size(); ++k) src.overruns[k] = overruns_[k].load(std::memory_order_relaxed);
  for (std::size_t k = 0; k < src.skipped.size(); ++k) src.skipped[k] = skipped_[k].load(std::memory_order_relaxed);
  if (!telemetry_.push(make_record(src, est, ctrl_.out))) telemetry_dropped_.fetch_add(1, std::memory_order_relaxed);
}

// ---------------------------------------------------------------------------------------------
// Background task: radio in and out, the PADS master's IR schedule, telemetry to the sinks.

// Control task → background (the ring has one producer: the control task).
void Vehicle::send(hal::Channel ch, std::uint8_t to, const Message& m) {
  if (!tx_ring_.push(OutgoingMessage{ch, to, m})) dropped_tx_.fetch_add(1, std::memory_order_relaxed);
}

// Background task only: onto the radio.
void Vehicle::transmit(const OutgoingMessage& o) {
  hal::RadioPacket p;
  p.channel = o.channel;
  p.to_mask = o.to_mask;
  p.from = static_cast<std::uint8_t>(sys_.id);
  p.sent_us = hw_.now_us();
  encode(o.msg, p);
  if (hw_.radio_send(p)) ++comm_.sent;
  else ++comm_.send_refused;
}

void Vehicle::radio_in() {
  hal::RadioPacket p;
  while (rx_ring_.pop(p)) {
    ++comm_.received;
    const auto m = decode(p);
    if (!m) {
      ++comm_.malformed;
      continue;
    }
    ControlEvent e;
    e.from = p.from;
    if (m->type == MsgType::NextIrTime) {
      sys_.tstamp_next_ir_ms.store(m->time_ms);
      continue;
    }
    if (m->type == MsgType::TestDone) continue;  // for the ground
    if (m->type == MsgType::Ground) {
      // Power is the background task's: it runs while the sphere is off and hears power on.
      if (m->command == sci::GroundCommandType::PowerOn) {
        if (!sys_.powered.load()) {
          power_epoch_.fetch_add(1);  // the control task starts from a clean ctrl
          reinit_estimator_.store(true);
          sys_.powered.store(true);
        }
        if (pads_wakeup_) pads_wakeup_->post();
        continue;
      }
      if (m->command == sci::GroundCommandType::PowerOff) {
        sys_.powered.store(false);
        thrusters_enabled_.store(false);
        continue;
      }
      e.cmd = m->command;
      e.test = m->test;
    } else {  // an SCI message of another sphere
      if (m->type == MsgType::State && p.from >= 1 && p.from <= 3) {
        peer_states_[p.from].store(m->state);
        peer_valid_.fetch_or(static_cast<std::uint8_t>(1U << p.from));
      }
      e.is_ground = false;
      e.sci = to_sci(*m);
    }
    if (!sys_.powered.load()) continue;
    if (!control_events_.push(e)) ++comm_.dropped_rings;  // background is this ring's only producer
  }
}

void Vehicle::background_task(hal::Millis now) {
  radio_in();
  // The PADS master schedules the global updates (3.2.2) and announces each flash's test-bed
  // time beforehand (tstampNextIR, B.2.3).
  if (sys_.pads_master && sys_.powered.load() && setup_.global_period > 0.0) {
    const auto period = static_cast<std::int64_t>(std::lround(setup_.global_period * 1000.0));
    if (next_flash_ms_ < 0) next_flash_ms_ = now + period;
    if (!next_ir_sent_ && now >= next_flash_ms_ - kNextIrLeadMs) {
      Message m;
      m.type = MsgType::NextIrTime;
      m.time_ms = static_cast<std::int32_t>(next_flash_ms_ + sys_.spheres_time_offset_ms.load());
      m.stamp_ms = static_cast<std::int32_t>(std::lround(spheres_time() * 1000.0));
      transmit(OutgoingMessage{hal::Channel::STS,
                               static_cast<std::uint8_t>(setup_.participants & ~sci::sphere_bit(sys_.id)), m});
      sys_.tstamp_next_ir_ms.store(m.time_ms);  // the master hears its own flash too
      next_ir_sent_ = true;
    }
    if (now >= next_flash_ms_) {
      hw_.request_ir_flash();
      next_flash_ms_ += period;
      next_ir_sent_ = false;
    }
  }
  OutgoingMessage o;
  while (tx_ring_.pop(o)) transmit(o);
  if (telemetry_outside_) return;
  if (!profile_) return drain_telemetry();
  const std::int64_t t0 = CpuProfile::now_ns();
  drain_telemetry();
  profile_->move(ProfilePart::Background, ProfilePart::Telemetry, CpuProfile::now_ns() - t0);
}

void Vehicle::set_profile(CpuProfile* profile) {
  profile_ = profile;
  module_times_.fill(0);
  program_.set_module_times(profile ? &module_times_ : nullptr);
}

// The control task's telemetry record; profiling, its time leaves the Control part.
void Vehicle::timed_telemetry(hal::Millis now, const State& est) {
  if (!profile_) return push_telemetry(now, est);
  const std::int64_t t0 = CpuProfile::now_ns();
  push_telemetry(now, est);
  profile_->move(ProfilePart::Control, ProfilePart::Telemetry, CpuProfile::now_ns() - t0);
}

void Vehicle::flush() {
  OutgoingMessage o;
  while (tx_ring_.pop(o)) transmit(o);
  drain_telemetry();
}

void Vehicle::drain_telemetry() {
  TelemetryRecord r;
  while (telemetry_.pop(r)) {
    if (!sink_) continue;
    // The first record of a test (begin test N, maneuver 1, test time 0) opens its file (5.2.5).
    if ((r.flags & kFlagTestRunning) && r.maneuver == 1 && r.test_time == 0.0) sink_->begin_test(r.sphere, r.test);
    sink_->write(r);
  }
}

VehicleReport Vehicle::report() const {
  const VehicleStatus st = status_.load();
  VehicleReport r;
  r.tests_completed = st.tests_completed;
  r.maneuvers_run = st.maneuvers_run;
  r.left_volume = left_volume_.load();
  r.aborted = aborted_.load();
  r.velocity_nulled = st.velocity_nulled;
  r.global_updates = global_updates_.load();
  r.global_rejected = global_rejected_.load();
  r.imu_dropped = imu_dropped_.load();
  r.tof_dropped = tof_dropped_.load();
  r.telemetry_dropped = telemetry_dropped_.load();
  r.reacquisitions = reacquisitions_.load();
  r.gyro_saturated_samples = gyro_saturated_samples_.load();
  r.fault_residual_peak = fault_peak_.load(std::memory_order_relaxed);
  r.lost_control_jobs = lost_control_jobs_.load(std::memory_order_relaxed);
  r.clock_jumps = sensor_clock_.jumps();
  r.clock_correction_us = sensor_clock_.correction_us();
  r.clock_rejected = sensor_clock_.rejected();
  r.radio_received = comm_.received;
  r.radio_malformed = comm_.malformed;
  if (const int f = fault_thruster_.load(std::memory_order_acquire); f != 0) {
    r.thruster_fault.thruster = std::abs(f);
    r.thruster_fault.kind = f > 0 ? ThrusterFaultKind::StuckOpen : ThrusterFaultKind::StuckClosed;
    r.thruster_fault.detected_us = fault_us_.load(std::memory_order_relaxed);
  }
  return r;
}

}  // namespace spheres::exec
