// Vehicle, its propulsion task (1 kHz, highest priority: on-times → valves, the volume rule) and
// the look-ahead the HIL lockstep plans with (preview_valves, next_unforeseen_ms).
#include "spheres/executive/vehicle.hpp"

#include <algorithm>

#include "spheres/executive/tasks.hpp"

namespace spheres::exec {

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

// Routine: the next tick takes no command and keeps the thrusters' enable as it is. A new
// estimate (PADS publishes one each IMU sample) is judged here as the tick would judge it for the
// volume rule, and taken by take_volume_estimate: it keeps the tick after each PADS job out of the
// spans' way. The lockstep asks after the millisecond's tasks; nothing changes these until a task
// runs again.
bool Vehicle::next_tick_routine() const {
  if (prop_command_.version() != prop_command_version_) return false;
  bool outside = prop_state_outside_;
  if (published_state_.version() != prop_state_version_) {
    std::uint32_t v = 0;
    outside = outside_volume(published_state_.load(v));
  }
  const bool left = left_volume_.load();
  if (outside && !left && sys_.powered.load(std::memory_order_relaxed) && acquired_.load(std::memory_order_acquire))
    return false;  // the rule would trip at the next tick
  return propulsion_enabled(left) == prop_.enabled() && prop_.stats().ticks >= 1;
}

void Vehicle::take_volume_estimate() {
  if (published_state_.version() != prop_state_version_)  // what the first of the ticks would take
    prop_state_outside_ = outside_volume(published_state_.load(prop_state_version_));
}

// Idle: a routine tick that charges nothing and sends nothing, and returns before its bookkeeping.
bool Vehicle::propulsion_idle() const {
  return next_tick_routine() && prop_.idle() && prop_last_mask_ == 0 && sent_valves_.open_mask == 0;
}

void Vehicle::count_idle_ticks(hal::Millis n, hal::Millis last_ms) {
  take_volume_estimate();
  prop_.count_idle_ticks(n, last_ms);
}

// Steady: routine ticks that, with every open valve's close time unchanged, send nothing: each of
// Propulsion::steady_ticks only charges the open valves a millisecond and counts them down.
hal::Millis Vehicle::propulsion_steady_ms(hal::Millis now) const {
  // The valves as sent are the valves as counted (the tick at now sent any change).
  if (!next_tick_routine() || prop_last_mask_ != prop_.mask() || sent_valves_.open_mask != prop_.mask()) return 0;
  return prop_.steady_ticks(now);
}

void Vehicle::count_steady_ticks(hal::Millis n, hal::Millis last_ms) {
  take_volume_estimate();
  prop_.count_steady_ticks(n, last_ms);
  const std::array<int, hal::kThrusters> used = prop_.take_used();
  for (std::size_t j = 0; j < used.size(); ++j)
    if (used[j] != 0) thruster_open_ms_[j].fetch_add(used[j], std::memory_order_relaxed);
}

// The valve states of this tick with each open valve's close timer (ValveCommand::open_for_ms):
// the driver ends the pulse on time by itself if a later tick runs late.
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

}  // namespace spheres::exec
