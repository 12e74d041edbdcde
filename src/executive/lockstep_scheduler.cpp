#include "spheres/executive/lockstep_scheduler.hpp"

namespace spheres::exec {

LockstepScheduler::LockstepScheduler(SimulatedHardware& hardware, std::vector<VehicleTasks*> vehicles)
    : hw_(hardware), vehicles_(std::move(vehicles)), next_control_(vehicles_.size(), 0) {}

hal::Millis LockstepScheduler::run(hal::Millis max_ms, const std::function<bool()>& stop) {
  const int bg_period = kPriorityTable[static_cast<std::size_t>(TaskId::Background)].period_ms;
  hal::Millis ran = 0;
  // Virtual time: lateness is zero by construction, run time is not measured (it would make the
  // run depend on the machine); the real-time scheduler measures both.
  while (ran < max_ms && !(stop && stop())) {
    hw_.step_1ms();
    const hal::Millis now = hw_.now_ms();
    for (std::size_t i = 0; i < vehicles_.size(); ++i) {
      VehicleTasks& v = *vehicles_[i];
      v.propulsion_task(now);
      v.timing(TaskId::Propulsion).record(0, 0, false);
      if (v.pads_has_work()) {
        v.pads_task(now);
        v.timing(TaskId::Pads).record(0, 0, false);
      }
      if (now >= next_control_[i]) {
        v.control_task(now);
        v.timing(TaskId::Control).record(0, 0, false);
        next_control_[i] += v.control_period_ms();  // drift-free; a changed period applies from now
        if (next_control_[i] <= now) next_control_[i] = now + v.control_period_ms();
      }
      if (now % bg_period == 0) {
        v.background_task(now);
        v.timing(TaskId::Background).record(0, 0, false);
      }
    }
    if (after_tick_) after_tick_(now);
    ++ran;
  }
  return ran;
}

}  // namespace spheres::exec
