#include "exec_link.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "node_options.hpp"

#include "spheres/hil/convert.hpp"

namespace spheres::hilnode {

ExecLink::ExecLink(hil::Participant& participant, int sphere)
    : sphere_(sphere),
      grants_(participant, sphere, bell_),
      imu_(participant, sphere, bell_),
      ir_(participant, sphere, bell_),
      tof_(participant, sphere, bell_),
      radio_rx_(participant, sphere, bell_),
      valves_(participant, sphere),
      ir_flash_(participant, sphere),
      radio_tx_(participant, sphere),
      report_(participant, sphere),
      plant_(participant, hil::kPlant, kLockstepLeaseMs) {}

void ExecLink::attach(const exec::Vehicle& vehicle, const exec::LockstepScheduler& scheduler) {
  vehicle_ = &vehicle;
  scheduler_ = &scheduler;
}

bool ExecLink::wait_plant(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  auto left = [&] {
    return std::max(std::chrono::milliseconds(1), std::chrono::duration_cast<std::chrono::milliseconds>(
                                                      until - std::chrono::steady_clock::now()));
  };
  const bool ok = grants_.reader().wait_matched(1, left()) && imu_.reader().wait_matched(1, left()) &&
         ir_.reader().wait_matched(1, left()) && tof_.reader().wait_matched(1, left()) &&
         radio_rx_.reader().wait_matched(1, left()) && valves_.writer().wait_matched(1, left()) &&
         ir_flash_.writer().wait_matched(1, left()) && radio_tx_.writer().wait_matched(1, left()) &&
         report_.writer().wait_matched(1, left());
  if (!ok)
    std::fprintf(stderr,
                 "sphere_exec %d: matched endpoints: grant %d imu %d ir %d tof %d radio_rx %d valves %d ir_flash %d "
                 "radio_tx %d report %d\n",
                 sphere_, grants_.reader().matched(), imu_.reader().matched(), ir_.reader().matched(),
                 tof_.reader().matched(), radio_rx_.reader().matched(), valves_.writer().matched(),
                 ir_flash_.writer().matched(), radio_tx_.writer().matched(), report_.writer().matched());
  return ok;
}

std::uint64_t ExecLink::samples_rejected() const {
  return stale_ + refused_ + grants_.rejected() + imu_.rejected() + ir_.rejected() + tof_.rejected() +
         radio_rx_.rejected();
}

// ---- commands ---------------------------------------------------------------------------------

void ExecLink::publish_valves(const hal::ValveCommand& cmd, bool cancel) {
  hil::to_wire(cmd, hil::Stamp{static_cast<std::uint8_t>(sphere_), 0, now_}, valve_sample_);
  valve_sample_.cancel(cancel);
  valves_.write(valve_sample_);
}

void ExecLink::set_valves(const hal::ValveCommand& cmd) {
  if (cmd.at_ms < foreseen_until_) {  // foreseen: checked against what went ahead once the ms is over
    issued_now_ = true;
    issued_ = cmd;
    return;
  }
  publish_valves(cmd, false);
}

void ExecLink::request_ir_flash() {
  hil::wire::IrFlashRequest r;
  r.stamp_ms(now_);
  ir_flash_.write(r);
}

bool ExecLink::radio_send(const hal::RadioPacket& packet) {
  hal::RadioPacket p = packet;
  p.from = static_cast<std::uint8_t>(sphere_);
  if (!hil::to_wire(p, hil::Stamp{static_cast<std::uint8_t>(sphere_), 0, now_}, radio_sample_)) return false;
  return radio_tx_.write(radio_sample_);
}

void ExecLink::check_foreseen() {
  const bool covered = now_ < foreseen_until_;
  const hal::ValveCommand* front = foreseen_count_ ? &foreseen_[foreseen_head_] : nullptr;
  const bool expected = front && front->at_ms == now_;
  if (covered) {
    const bool same = issued_now_ == expected && (!expected || front->open_mask == issued_.open_mask);
    if (expected) {
      foreseen_head_ = (foreseen_head_ + 1) % kForesight;
      --foreseen_count_;
    }
    if (!same) {
      // A wake event changed what the propulsion task did: the actual command (or a cancel) voids
      // what went ahead from this millisecond on; the plant stopped here for the wake.
      ++counters_.revisions;
      if (issued_now_) publish_valves(issued_, false);
      else publish_valves(hal::ValveCommand{now_, 0}, true);
      foreseen_count_ = 0;
      foreseen_head_ = 0;
      foreseen_until_ = now_ + 1;
    }
  }
  issued_now_ = false;
}

// ---- windows ----------------------------------------------------------------------------------

void ExecLink::send_report(bool done_flag, bool last) {
  hal::Millis next = hil::kNoNextAction;
  hal::Millis wake_until = now_;
  if (vehicle_ && scheduler_ && !last) {
    next = std::min(vehicle_->next_unforeseen_ms(now_, scheduler_->next_control_ms(0)),
                    now_ + static_cast<hal::Millis>(kForesight));
    const std::size_t n = vehicle_->preview_valves(now_, next, scratch_.data(), scratch_.size(), wake_until);
    for (std::size_t i = 0; i < n; ++i) {
      const hal::ValveCommand& c = scratch_[i];
      if (c.at_ms < foreseen_until_) continue;  // went ahead with an earlier report
      if (foreseen_count_ == kForesight) {       // cannot remember more: foresee no further
        next = c.at_ms;
        break;
      }
      publish_valves(c, false);
      foreseen_[(foreseen_head_ + foreseen_count_) % kForesight] = c;
      ++foreseen_count_;
      ++counters_.foreseen_sent;
    }
    foreseen_until_ = std::max(foreseen_until_, next);
  }
  report_sample_.reached_ms(now_);
  report_sample_.next_ms(next);
  report_sample_.wake_until_ms(wake_until);
  report_sample_.valve_seq(valves_.seq());
  report_sample_.ir_flash_seq(ir_flash_.seq());
  report_sample_.radio_seq(radio_tx_.seq());
  report_sample_.telemetry_seq(telemetry_seq_ ? *telemetry_seq_ : 0);
  report_sample_.done(done_flag);
  report_sample_.last(last);
  report_.write(report_sample_);
}

bool ExecLink::window_end(bool done_flag) {
  if (now_ > 0) check_foreseen();
  if (now_ < granted_) return false;
  if (end_of_run_) return true;
  send_report(done_flag, false);
  auto waited = std::chrono::microseconds(0);
  std::int64_t plant_seen_ms = plant_.onboard_ms();
  const auto slice = std::chrono::microseconds(100000);  // also the resend period of a first report
  for (;;) {
    hil::wire::Grant g;
    while (grants_.pop(g)) {
      pending_grant_ = g;
      have_pending_grant_ = true;
    }
    if (have_pending_grant_ && pending_grant_.grant_until_ms() >= now_) {
      const hil::wire::Grant& p = pending_grant_;
      const bool complete = imu_.last_seq() >= p.imu_seq() && ir_.last_seq() >= p.ir_seq() &&
                            tof_.last_seq() >= p.tof_seq() && radio_rx_.last_seq() >= p.radio_seq();
      if (complete && p.grant_until_ms() > now_) {
        granted_ = p.grant_until_ms();
        end_of_run_ = p.end_of_run();
        ++counters_.windows;
        return false;
      }
      if (complete && p.end_of_run()) {
        end_of_run_ = true;
        return true;
      }
    }
    if (stop_flag_ && stop_flag_->load()) return true;
    if (plant_.gone()) {
      // What guarded_main makes of the exception below (exit 2), also when the unwinding's DDS
      // teardown finds a lock the dead plant held.
      hilnode::exit_on_teardown_failure("sphere_exec " + std::to_string(sphere_), hilnode::kExitBadInput);
      throw std::runtime_error("sphere " + std::to_string(sphere_) +
                               ": sphere_plant vanished (its heartbeat lapsed) at t = " + std::to_string(now_) + " ms");
    }
    if (!bell_.wait_for(slice)) {
      // Until the first grant, the report may have gone out before the plant's reader knew this
      // writer (a data-sharing reader starts at the writer's newest sample): say it again.
      if (counters_.windows == 0) send_report(done_flag, false);
      waited += slice;
      // Waiting is no fault while the plant's time moves on (its heartbeat carries its tick): only
      // a plant that stood still for the whole timeout is.
      if (const std::int64_t plant_ms = plant_.onboard_ms(); plant_ms != plant_seen_ms) {
        plant_seen_ms = plant_ms;
        waited = std::chrono::microseconds(0);
      }
      if (waited >= grant_timeout_)
        throw std::runtime_error("sphere " + std::to_string(sphere_) + ": sphere_plant made no progress for " +
                                 std::to_string(grant_timeout_.count() / 1000) + " s (its time stayed at " +
                                 std::to_string(plant_seen_ms) + " ms) and sent no grant");
    }
  }
}

void ExecLink::final_report(bool done_flag, std::uint32_t telemetry_seq) {
  const std::uint32_t* keep = telemetry_seq_;
  telemetry_seq_ = &telemetry_seq;
  send_report(done_flag, true);
  telemetry_seq_ = keep;
}

bool ExecLink::wait_plant_gone(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (grants_.reader().matched() > 0) {
    if (std::chrono::steady_clock::now() >= until) return false;
    bell_.wait_for(std::chrono::microseconds(10000));
  }
  return true;
}

// ---- events -----------------------------------------------------------------------------------

template <class InboxT, class Hal>
void ExecLink::deliver(InboxT& inbox, Hal& scratch, void (hal::HardwareListener::*on)(const Hal&)) {
  while (const auto* s = inbox.peek()) {
    if (s->stamp_ms() > now_) return;
    typename InboxT::Type w;
    inbox.pop(w);
    if (w.stamp_ms() < now_) {  // belongs to a millisecond already run: time went backwards
      ++stale_;
      continue;
    }
    if (!hil::from_wire(w, scratch)) {
      ++refused_;
      continue;
    }
    if (listener_) (listener_->*on)(scratch);
  }
}

void ExecLink::step_1ms() {
  ++now_;
  // The in-process plant's order within a millisecond (plant.cpp): IMU, IR, ToF, radio.
  hal::ImuSample imu;
  hal::IrEvent ir;
  hal::RadioPacket radio;
  deliver(imu_, imu, &hal::HardwareListener::on_imu);
  deliver(ir_, ir, &hal::HardwareListener::on_ir);
  deliver(tof_, tof_scratch_, &hal::HardwareListener::on_tof);
  deliver(radio_rx_, radio, &hal::HardwareListener::on_radio);
}

}  // namespace spheres::hilnode
