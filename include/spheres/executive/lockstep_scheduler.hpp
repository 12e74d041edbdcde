// Lockstep scheduler (docs/DESIGN.md §3): virtual time, one thread, the same tasks as the real-time
// scheduler in a fixed order each millisecond — hardware step (events), then for each vehicle in
// id order: propulsion, PADS (if data waits), control (if its period is due), background (if due).
// Nothing depends on the wall clock, so the same seed gives bit-identical runs, as fast as the
// CPU allows.
#pragma once

#include <functional>
#include <vector>

#include "spheres/executive/cpu_profile.hpp"
#include "spheres/executive/tasks.hpp"

namespace spheres::exec {

class LockstepScheduler {
 public:
  LockstepScheduler(hal::SteppedHardware& hardware, std::vector<VehicleTasks*> vehicles);
  /// Runs until `stop()` returns true (checked every millisecond) or `max_ms` have passed.
  /// Returns the milliseconds run.
  hal::Millis run(hal::Millis max_ms, const std::function<bool()>& stop);
  /// Called every millisecond after the tasks (ground station, progress display, …), and after
  /// a quiet span with its last millisecond.
  void set_after_tick(std::function<void(hal::Millis)> f) { after_tick_ = std::move(f); }
  /// Profiling (sphere_sim bench speed): every job is timed with the profile's clock into its
  /// task's part, and the loop's whole time into total_ns; the hardware step's share is the
  /// hardware's to record (the simulation harness puts its plant step in Plant). Null: off.
  void set_profile(CpuProfile* profile) { profile_ = profile; }
  /// Quiet spans (on by default): milliseconds in which no task has work and the hardware has
  /// nothing to deliver are flown in one SteppedHardware::step_quiet call (skip_quiet). The
  /// result is the same, byte for byte; off, every millisecond is stepped (for the tests that
  /// show it, and for a run paced to the wall clock).
  void set_quiet_spans(bool on) { quiet_spans_ = on; }
  std::uint64_t quiet_spans_run() const { return quiet_spans_run_; }  ///< spans flown
  hal::Millis quiet_ms_run() const { return quiet_ms_run_; }           ///< milliseconds in them
  /// Busy spans (with quiet spans on): milliseconds in which the vehicles' propulsion only counts
  /// open valves down and the hardware only thrusts are flown in one SteppedHardware::step_busy
  /// call; also the same bytes.
  std::uint64_t busy_spans_run() const { return busy_spans_run_; }
  hal::Millis busy_ms_run() const { return busy_ms_run_; }
  /// The millisecond vehicle `index` (constructor order) runs its next control job.
  hal::Millis next_control_ms(std::size_t index) const { return next_control_[index]; }

 private:
  hal::Millis skip_quiet(hal::Millis now, hal::Millis left);
  hal::SteppedHardware& hw_;
  std::vector<VehicleTasks*> vehicles_;
  std::vector<hal::Millis> next_control_;
  std::vector<char> idle_;  // skip_quiet: each vehicle's propulsion_idle() at the span's start
  std::function<void(hal::Millis)> after_tick_;
  CpuProfile* profile_ = nullptr;
  bool quiet_spans_ = true;
  std::uint64_t quiet_spans_run_ = 0;
  hal::Millis quiet_ms_run_ = 0;
  std::uint64_t busy_spans_run_ = 0;
  hal::Millis busy_ms_run_ = 0;
};

}  // namespace spheres::exec
