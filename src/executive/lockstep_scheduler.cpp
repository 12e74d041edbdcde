#include "spheres/executive/lockstep_scheduler.hpp"

#include <time.h>

namespace spheres::exec {
namespace {

// CPU time of the calling thread [ns]: a job's cost without the wall clock's noise (another
// process preempting the simulation does not count against the job).
std::int64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// The profile part of each task, in TaskId order.
constexpr ProfilePart kProfilePartOf[kTaskCount] = {ProfilePart::Propulsion, ProfilePart::Pads, ProfilePart::Control,
                                                    ProfilePart::Background};

}  // namespace

LockstepScheduler::LockstepScheduler(hal::SteppedHardware& hardware, std::vector<VehicleTasks*> vehicles)
    : hw_(hardware), vehicles_(std::move(vehicles)), next_control_(vehicles_.size(), 0), idle_(vehicles_.size(), 0) {}

hal::Millis LockstepScheduler::run(hal::Millis max_ms, const std::function<bool()>& stop) {
  const int bg_period = kPriorityTable[static_cast<std::size_t>(TaskId::Background)].period_ms;
  hal::Millis ran = 0;
  // Virtual time: lateness is zero by construction; a job's cost is its thread CPU time. Reading
  // that clock is a system call (0.2–0.5 µs here, more than a propulsion tick; ~0.7 µs on a busy
  // VM host), so run times are sampled: one in 128 control jobs, one in 4096 propulsion ticks, one
  // in 512 of the others, chosen by count (the same jobs every run; the first of each task is
  // always measured; after a quiet span, whose idle ticks count as jobs, the next tick run is
  // measured when it is due). Four times denser sampling (~80 reads a simulated second with three
  // spheres) cost example 3's flight 2 %; denser still, 4 %. The figures go to the summary only,
  // never into telemetry or the flight, so runs stay bit-reproducible.
  auto sample_every = [](TaskId id) -> std::uint64_t {
    return id == TaskId::Propulsion ? 4096 : id == TaskId::Control ? 128 : 512;
  };
  CpuProfile* const profile = profile_;
  auto job = [profile, sample_every](VehicleTasks& v, TaskId id, auto&& body) {
    TimingStats& t = v.timing(id);
    if (profile) {  // every job timed with the profile's cheap clock instead of sampled
      const std::int64_t t0 = CpuProfile::now_ns();
      body();
      const std::int64_t dt = CpuProfile::now_ns() - t0;
      profile->add(kProfilePartOf[static_cast<std::size_t>(id)], dt);
      t.record(0, dt, false);
      return;
    }
    if (t.run_samples() * sample_every(id) > t.samples()) {  // (quiet spans count jobs by the many)
      body();
      t.record_unmeasured();
      return;
    }
    const std::int64_t t0 = thread_cpu_ns();
    body();
    t.record(0, thread_cpu_ns() - t0, false);
  };
  const std::int64_t loop0 = profile ? CpuProfile::now_ns() : 0;
  while (ran < max_ms && !(stop && stop())) {
    hw_.step_1ms();
    const hal::Millis now = hw_.now_ms();
    for (std::size_t i = 0; i < vehicles_.size(); ++i) {
      VehicleTasks& v = *vehicles_[i];
      // Within a millisecond: propulsion first, so a command the control job hands over in
      // millisecond t starts at the propulsion tick of t + 1 (propulsion.hpp), as in real time.
      job(v, TaskId::Propulsion, [&] { v.propulsion_task(now); });
      if (v.pads_has_work()) job(v, TaskId::Pads, [&] { v.pads_task(now); });
      if (now >= next_control_[i]) {
        job(v, TaskId::Control, [&] { v.control_task(now); });
        next_control_[i] += v.control_period_ms();  // drift-free; a changed period applies from now
        if (next_control_[i] <= now) next_control_[i] = now + v.control_period_ms();
      }
      if (now % bg_period == 0) job(v, TaskId::Background, [&] { v.background_task(now); });
    }
    if (after_tick_) after_tick_(now);
    ++ran;
    if (quiet_spans_) ran += skip_quiet(now, max_ms - ran);
  }
  if (profile) profile->total_ns += CpuProfile::now_ns() - loop0;
  return ran;
}

// A quiet span: the milliseconds after `now` in which no task has work — every vehicle's
// propulsion idle, no PADS data, no control or background job due — and the hardware delivers
// nothing and takes nothing (SteppedHardware::quiet_ms). Flying them one by one would run the
// same calls to the same effect: the tasks would return at once and the stop test would not
// change its answer (the hardware's quiet_ms bounds it: sim's done() waits for a tick). So they
// go in one call, and each vehicle counts them as idle propulsion ticks.
//
// A busy span is the same with valves open: some vehicle's propulsion only counts its open valves'
// on-times down (propulsion_steady_ms: no valve opens, closes or is sent before the span ends) and
// the hardware's steps are its own work — the thrust, the driver's timers — with nothing to
// deliver (SteppedHardware::busy_ms). The hardware steps each of its milliseconds (step_busy);
// each vehicle counts them as idle or steady ticks. Most of a pulse's milliseconds are these.
hal::Millis LockstepScheduler::skip_quiet(hal::Millis now, hal::Millis left) {
  if (left <= 1) return 0;  // the last millisecond of the run is a step of its own
  const auto bg_period = static_cast<hal::Millis>(kPriorityTable[static_cast<std::size_t>(TaskId::Background)].period_ms);
  hal::Millis n = std::min(left - 1, (now / bg_period + 1) * bg_period - now - 1);
  bool all_idle = true;
  for (std::size_t i = 0; i < vehicles_.size() && n > 0; ++i) {
    const VehicleTasks& v = *vehicles_[i];
    if (v.pads_has_work()) return 0;
    n = std::min(n, next_control_[i] - now - 1);
    idle_[i] = v.propulsion_idle();
    if (idle_[i]) continue;
    all_idle = false;
    n = std::min(n, v.propulsion_steady_ms(now));
  }
  if (n <= 0) return 0;
  const hal::Millis quiet = all_idle ? hw_.quiet_ms() : 0;
  const bool busy = quiet <= 0;
  n = std::min(n, busy ? hw_.busy_ms() : quiet);
  if (n <= 0) return 0;
  if (busy) hw_.step_busy(n);
  else hw_.step_quiet(n);
  for (std::size_t i = 0; i < vehicles_.size(); ++i) {
    VehicleTasks& v = *vehicles_[i];
    if (idle_[i]) v.count_idle_ticks(n, now + n);
    else v.count_steady_ticks(n, now + n);
    v.timing(TaskId::Propulsion).record_unmeasured(static_cast<std::uint64_t>(n));
  }
  if (busy) {
    ++busy_spans_run_;
    busy_ms_run_ += n;
  } else {
    ++quiet_spans_run_;
    quiet_ms_run_ += n;
  }
  if (after_tick_) after_tick_(now + n);
  return n;
}

}  // namespace spheres::exec
