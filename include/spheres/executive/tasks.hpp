// The four flight tasks of one vehicle (Section 4.1; docs/DESIGN.md §3) as a scheduler sees them, and
// the one priority table every scheduler uses (highest first, as the DSP interrupts were):
//   propulsion 1 kHz > PADS (data-triggered by each IMU sample and each ToF frame)
//   > control (controlFrequency, changeable at run time) > background (radio, housekeeping
//   messages, telemetry, PADS master's IR schedule).
// The schedulers (lockstep and real time) call the same task functions; only when differs.
// An overrun (F Prime's "slip") is a job that ran longer than its budget or was released a whole
// period late; each is counted per task.
#pragma once

#include <array>
#include <cstdint>

#include "spheres/executive/timing_stats.hpp"
#include "spheres/hal/stepped_hardware.hpp"
#include "spheres/hal/types.hpp"

namespace spheres::exec {

enum class TaskId : int { Propulsion = 0, Pads = 1, Control = 2, Background = 3 };
constexpr int kTaskCount = 4;

struct TaskPriority {
  TaskId id;
  const char* name;
  int fifo_priority;  ///< SCHED_FIFO priority where permitted
  int nice;           ///< fallback niceness otherwise
  int period_ms;      ///< 0: data-triggered; for control: the default (controlFrequency can change it)
  int budget_us;      ///< run-time budget of one job: a job that runs longer is an overrun
};

/// The one priority table (PX4 style): every thread's priority comes from here. Budgets follow
/// the periods (half of each, a tenth of control's 100 ms), each ≥ 3× the CPU time a job really
/// costs: p99 per job, three spheres, `sphere_sim bench jitter --lockstep` — propulsion 6 µs,
/// PADS 13 µs, control 4 µs, background 6 µs (src/executive/README.md, "Where the budgets …").
constexpr std::array<TaskPriority, kTaskCount> kPriorityTable = {{
    {TaskId::Propulsion, "propulsion", 80, -15, 1, 500},
    {TaskId::Pads, "pads", 70, -10, 0, 5000},       // half the 10 ms IMU period
    {TaskId::Control, "control", 60, -5, 100, 10000},
    {TaskId::Background, "background", 50, 0, 10, 5000},
}};
/// The in-process plant stands for the hardware: it runs above every flight task.
constexpr int kPlantFifoPriority = 85;
/// The HIL link's sender (sphere_exec): the "bus driver" that puts the flight tasks' queued
/// commands on DDS, whose writes allocate. Above every flight task, below the plant.
constexpr int kLinkFifoPriority = 82;

constexpr const char* task_name(TaskId id) { return kPriorityTable[static_cast<std::size_t>(id)].name; }

class VehicleTasks {
 public:
  virtual ~VehicleTasks() = default;
  virtual int sphere_id() const = 0;
  /// Propulsion tick of millisecond `now_ms` (onboard clock).
  virtual void propulsion_task(hal::Millis now_ms) = 0;
  /// True when the next propulsion ticks, until a task runs or the hardware delivers an event,
  /// would only count themselves (no command or estimate to take, every valve closed and sent
  /// closed): the lockstep may then skip them (quiet spans). Default: never.
  virtual bool propulsion_idle() const { return false; }
  /// Counts n idle propulsion ticks, the last at `last_ms`, as n propulsion_task calls would
  /// (only when propulsion_idle()).
  virtual void count_idle_ticks(hal::Millis /*n*/, hal::Millis /*last_ms*/) {}
  /// Busy spans: how many propulsion ticks after the one of `now_ms` would only count the open
  /// valves' on-times down (no command or estimate to act on, no valve opening, closing or sent):
  /// the lockstep may count them while the hardware steps the thrust (skip_quiet). Default: none.
  virtual hal::Millis propulsion_steady_ms(hal::Millis /*now_ms*/) const { return 0; }
  /// Counts n such ticks, the last at `last_ms`, as n propulsion_task calls would.
  virtual void count_steady_ticks(hal::Millis /*n*/, hal::Millis /*last_ms*/) {}
  /// True when an IMU sample or a ToF frame is waiting for the PADS task.
  virtual bool pads_has_work() const = 0;
  virtual void pads_task(hal::Millis now_ms) = 0;
  /// Current control period (1/controlFrequency) [ms].
  virtual int control_period_ms() const = 0;
  virtual void control_task(hal::Millis now_ms) = 0;
  virtual void background_task(hal::Millis now_ms) = 0;
  /// Timing figures per task, written by the scheduler (each task's by its own thread).
  virtual TimingStats& timing(TaskId id) = 0;
  /// Called by the scheduler from the task's thread when a job overran, so the vehicle can put
  /// the counts in its telemetry (thread-safe counters, unlike timing()).
  virtual void on_overrun(TaskId) {}
  /// Likewise when a periodic task let `periods` releases pass after an overrun (it skips to its
  /// next period instead of running them back to back).
  virtual void on_skipped(TaskId, std::uint64_t /*periods*/) {}
};


}  // namespace spheres::exec
