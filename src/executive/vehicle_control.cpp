// Vehicle, its control task: housekeeping (B.3.6, Fig. 4-5; housekeeping.hpp) around the
// maneuver's module sequence, the thruster command to propulsion, status and the telemetry record.
#include "spheres/executive/vehicle.hpp"

#include <algorithm>
#include <cmath>

namespace spheres::exec {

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
  src.ir_flash = ir_flashed_.exchange(false, std::memory_order_relaxed);
  src.reacquisitions = reacquisitions_.load(std::memory_order_relaxed);
  for (std::size_t k = 0; k < src.overruns.size(); ++k) src.overruns[k] = overruns_[k].load(std::memory_order_relaxed);
  for (std::size_t k = 0; k < src.skipped.size(); ++k) src.skipped[k] = skipped_[k].load(std::memory_order_relaxed);
  if (!telemetry_.push(make_record(src, est, ctrl_.out))) telemetry_dropped_.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace spheres::exec
