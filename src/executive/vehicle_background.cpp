// Vehicle, its background task: radio in and out (radio_protocol.hpp), power on and off, the PADS
// master's IR schedule (3.2.2, B.2.3), telemetry to the sinks.
#include "spheres/executive/vehicle.hpp"

#include <algorithm>
#include <cmath>

#include "spheres/executive/realtime_scheduler.hpp"

namespace spheres::exec {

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
      ir_flashed_.store(true, std::memory_order_relaxed);  // the next record says so (the view draws it)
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
  if (!telemetry_.peek()) return;  // most ticks have none: no record is built (and zeroed) for nothing
  TelemetryRecord r;
  while (telemetry_.pop(r)) {
    if (!sink_) continue;
    // The first record of a test (begin test N, maneuver 1, test time 0) opens its file (5.2.5).
    if ((r.flags & kFlagTestRunning) && r.maneuver == 1 && r.test_time == 0.0) sink_->begin_test(r.sphere, r.test);
    sink_->write(r);
  }
}

}  // namespace spheres::exec
