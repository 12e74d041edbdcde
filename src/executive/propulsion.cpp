#include "spheres/executive/propulsion.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace spheres::exec {

void Propulsion::command(const std::array<int, hal::kThrusters>& on_ms, hal::Millis start_ms) {
  if (!enabled_) return;
  pending_ = on_ms;
  command_start_ = start_ms;
  command_pending_ = true;
}

void Propulsion::set_enabled(bool enabled) {
  enabled_ = enabled;
  if (!enabled) {
    remaining_.fill(0);
    command_pending_ = false;
    mask_ = 0;
  }
}

void Propulsion::count_idle_ticks(hal::Millis n, hal::Millis last_ms) {
  if (n <= 0) return;
  const hal::Millis first = last_ms - n + 1;
  const hal::Millis elapsed = started_ ? first - last_tick_ : 1;
  started_ = true;
  last_tick_ = last_ms;
  stats_.ticks += static_cast<std::uint64_t>(n);
  if (elapsed > 1) ++stats_.late_ticks;
  stats_.max_gap_ms = std::max(stats_.max_gap_ms, n > 1 ? std::max<hal::Millis>(elapsed, 1) : elapsed);
}

hal::Millis Propulsion::steady_ticks(hal::Millis now) const {
  if (!started_ || last_tick_ != now || !enabled_ || command_pending_ || mask_ == 0) return 0;
  int least = 1000000;
  for (int j = 0; j < hal::kThrusters; ++j)
    if ((mask_ >> j) & 1U) least = std::min(least, remaining_[static_cast<std::size_t>(j)]);
  return std::max(least - 1, 0);
}

void Propulsion::count_steady_ticks(hal::Millis n, hal::Millis last_ms) {
  if (n <= 0) return;
  if (n > steady_ticks(last_ms - n)) throw std::logic_error("Propulsion::count_steady_ticks: not steady for " + std::to_string(n) + " ticks");
  // What tick() does at 1 ms after the previous one with every open valve's on-time left above 1 ms:
  // charge 1 ms to each open valve (and the tank) and count it down; nothing else changes.
  const auto ms = static_cast<int>(n);
  for (int j = 0; j < hal::kThrusters; ++j) {
    if (!((mask_ >> j) & 1U)) continue;
    const auto jj = static_cast<std::size_t>(j);
    used_[jj] += ms;
    tank_time_ms_ += ms;
    remaining_[jj] -= ms;
  }
  last_tick_ = last_ms;
  stats_.ticks += static_cast<std::uint64_t>(n);
  stats_.max_gap_ms = std::max<hal::Millis>(stats_.max_gap_ms, 1);
}

std::uint16_t Propulsion::tick(hal::Millis now) {
  const hal::Millis elapsed = started_ ? now - last_tick_ : 1;
  started_ = true;
  last_tick_ = now;
  ++stats_.ticks;
  if (elapsed > 1) ++stats_.late_ticks;
  stats_.max_gap_ms = std::max(stats_.max_gap_ms, elapsed);

  // Most ticks: every valve closed (then no on-time is left: the mask is the valves with time
  // left) and no command waiting. Nothing to charge, nothing to open.
  if (mask_ == 0 && !command_pending_) return 0;

  // Charge the time since the previous tick to the valves that were open (the previous mask).
  for (int j = 0; j < hal::kThrusters; ++j) {
    auto& r = remaining_[static_cast<std::size_t>(j)];
    if (!((mask_ >> j) & 1U)) continue;
    const int open_ms = static_cast<int>(std::max<hal::Millis>(elapsed, 0));
    const int due = std::min(r, open_ms);
    // The valve driver's close timer (ValveCommand::open_for_ms) ended the pulse at its on-time
    // even if this tick came later: only `due` ms were open.
    used_[static_cast<std::size_t>(j)] += due;
    tank_time_ms_ += due;
    if (open_ms > r) {  // the tick came past the valve's close: the timer closed it, not this tick
      const int over = open_ms - r;
      stats_.overshoot_ms += over;
      stats_.max_overshoot_ms = std::max<std::int64_t>(stats_.max_overshoot_ms, over);
    }
    r -= due;
  }
  // A new command starts at the first tick at or after its start_ms (the tick after the control
  // job that computed it) and runs its whole on-time from the tick that applies it: a late tick
  // shifts a pulse but never shortens it, as the DSP's propulsion interrupt counted the on-times
  // from the interrupt that took them (B.2.4). The delay is counted.
  if (command_pending_ && now >= command_start_) {
    command_pending_ = false;
    const hal::Millis late = now - command_start_;
    if (late > 0) {
      ++stats_.late_starts;
      stats_.max_start_delay_ms = std::max(stats_.max_start_delay_ms, late);
    }
    for (int j = 0; j < hal::kThrusters; ++j)
      remaining_[static_cast<std::size_t>(j)] = std::clamp(pending_[static_cast<std::size_t>(j)], 0, 1000000);
  }
  std::uint16_t mask = 0;
  if (enabled_)
    for (int j = 0; j < hal::kThrusters; ++j)
      if (remaining_[static_cast<std::size_t>(j)] > 0) mask = static_cast<std::uint16_t>(mask | (1U << j));
  mask_ = mask;
  return mask_;
}

std::array<int, hal::kThrusters> Propulsion::take_used() {
  const auto u = used_;
  used_.fill(0);
  return u;
}

}  // namespace spheres::exec
