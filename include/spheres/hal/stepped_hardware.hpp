// The hardware's clock, and hardware that advances when told (docs/DESIGN.md §3, §7). Every scheduler
// reads the onboard time from the hardware's clock — there is one clock, the hardware's — so the
// same executive runs against the in-process plant, the plant over DDS and real hardware:
//   lockstep: the scheduler steps a SteppedHardware one propulsion tick at a time and runs the
//             tasks of that millisecond (the in-process plant; the DDS plant grants windows);
//   real time: the hardware's clock advances by itself (an in-process plant is stepped by the
//             scheduler's plant thread against the wall clock; over DDS the plant's time stamps).
#pragma once

#include "spheres/hal/types.hpp"

namespace spheres::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual Millis now_ms() const = 0;  ///< onboard time [ms]; safe to call from any thread
};

class SteppedHardware : public Clock {
 public:
  virtual void step_1ms() = 0;  ///< advance one propulsion tick and deliver that millisecond's events
  /// Quiet spans: how many of the milliseconds after now_ms() the hardware can advance in one go
  /// because none delivers an event, takes an input or is watched by the harness. The lockstep
  /// skips them when no flight task has work either (lockstep_scheduler.hpp). 0: the next
  /// millisecond must be a step_1ms (the default: a hardware that cannot tell).
  virtual Millis quiet_ms() const { return 0; }
  /// Advances n <= quiet_ms() milliseconds, as n calls of step_1ms would.
  virtual void step_quiet(Millis n) {
    for (Millis k = 0; k < n; ++k) step_1ms();
  }
  /// Busy spans: as quiet_ms, but valves may be open — milliseconds whose steps are the hardware's
  /// own work (thrust, the valve driver's close timers) and deliver no event, take no input and
  /// are not watched by the harness. The lockstep flies them in one call when every vehicle's
  /// propulsion only counts down (VehicleTasks::propulsion_steady_ms). 0: none (the default).
  virtual Millis busy_ms() const { return 0; }
  /// Advances n <= busy_ms() milliseconds, as n calls of step_1ms would.
  virtual void step_busy(Millis n) {
    for (Millis k = 0; k < n; ++k) step_1ms();
  }
};

}  // namespace spheres::hal
