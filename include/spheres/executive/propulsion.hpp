// The propulsion task's state machine (Section 4.1; prop of B.2.4): at 1 kHz it counts down the
// commanded on-times, drives the valves, and accumulates thrustersUsed and tankTime. Each valve
// command carries every open valve's remaining on-time, which arms the valve driver's close timer
// (hal::ValveCommand::open_for_ms): a pulse ends on time even when the tick that would end it runs
// late (a host stall). A late tick (the thread woke k > 1 ms after the previous one) charges the
// whole elapsed time at once: every valve whose on-time expired meanwhile is closed in its state
// too, charged only its on-time, and how far the tick came past the close is recorded as
// overshoot — a valve never stays open because a tick was late.
//
// When a command takes effect (the same rule in both schedulers): the control job that runs in
// millisecond t hands its on-times over with start_ms = t + 1, the first propulsion tick after
// the job (in millisecond t the propulsion tick has already run: it has the highest priority).
// From that tick each valve stays open for exactly its on-time, so a pulse of u ms gives u ms of
// valve-open time and u − τ of thrust (Eq. 2.3), and a valve whose next command arrives as its
// on-time ends stays open without a gap (the held-open case of Eq. 2.3, τ = 0).
#pragma once

#include <array>
#include <cstdint>

#include "spheres/hal/types.hpp"

namespace spheres::exec {

struct PropulsionStats {
  std::uint64_t ticks = 0;
  std::uint64_t late_ticks = 0;           ///< ticks more than 1 ms after the previous one
  std::int64_t max_gap_ms = 0;            ///< longest time between two ticks
  std::int64_t overshoot_ms = 0;          ///< late ticks' time past valves' closes (timers closed them), summed
  std::int64_t max_overshoot_ms = 0;      ///< worst single valve
  std::uint64_t late_starts = 0;          ///< commands applied after their start_ms (a late tick)
  std::int64_t max_start_delay_ms = 0;    ///< the worst of those delays
};

class Propulsion {
 public:
  /// New on-times (ms) for thrusters 1..12, counted from the first tick at or after `start_ms`.
  /// Replaces whatever remains of the previous command (prop.thrusters, B.2.4).
  void command(const std::array<int, hal::kThrusters>& on_ms, hal::Millis start_ms);
  /// Runs the tick of time now_ms; returns the valve mask to apply (bit i = thruster i+1).
  std::uint16_t tick(hal::Millis now_ms);
  /// True when the next tick() would only count itself: started, every valve closed (so no
  /// on-time left) and no command waiting.
  bool idle() const { return started_ && mask_ == 0 && !command_pending_; }
  /// Counts n idle ticks, 1 ms apart and the last at last_ms, as those n tick() calls would.
  void count_idle_ticks(hal::Millis n, hal::Millis last_ms);
  /// Busy spans: how many ticks after the one at now_ms (which must have been the last) would
  /// only count the open valves' on-times down — enabled, no command waiting, some valve open and
  /// none reaching the end of its on-time (that tick changes the mask): the least on-time left,
  /// less one. 0 when the next tick has more to do, and when every valve is closed (idle()).
  hal::Millis steady_ticks(hal::Millis now_ms) const;
  /// Counts n steady ticks, 1 ms apart and the last at last_ms, as those n tick() calls would
  /// (n <= steady_ticks(last_ms - n)): each open valve is charged n ms (take_used) and has n ms less.
  void count_steady_ticks(hal::Millis n, hal::Millis last_ms);
  /// Thrusters disabled (abort, out of volume, power off, control off): all closed now and every
  /// command ignored until enabled again.
  void set_enabled(bool enabled);
  bool enabled() const { return enabled_; }

  std::uint16_t mask() const { return mask_; }
  const std::array<int, hal::kThrusters>& remaining() const { return remaining_; }
  /// On-time of each thruster since the last call (prop.thrustersUsed; the PADS propagation reads
  /// and clears it), in ms.
  std::array<int, hal::kThrusters> take_used();
  std::int64_t tank_time_ms() const { return tank_time_ms_; }  ///< sys.tankTime: summed open ms
  const PropulsionStats& stats() const { return stats_; }

 private:
  std::array<int, hal::kThrusters> remaining_{};
  std::array<int, hal::kThrusters> used_{};
  std::uint16_t mask_ = 0;
  bool enabled_ = true;
  bool started_ = false;
  hal::Millis last_tick_ = 0;
  hal::Millis command_start_ = 0;
  bool command_pending_ = false;
  std::array<int, hal::kThrusters> pending_{};
  std::int64_t tank_time_ms_ = 0;
  PropulsionStats stats_;
};

}  // namespace spheres::exec
