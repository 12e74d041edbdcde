#include "spheres/executive/realtime_scheduler.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <semaphore.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <optional>

#include "spheres/util/alloc_probe.hpp"

namespace spheres::exec {
namespace {

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t t) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t / 1000000000LL);
  ts.tv_nsec = static_cast<long>(t % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

Wakeup::Wakeup() : sem_(new sem_t) { sem_init(static_cast<sem_t*>(sem_), 0, 0); }
Wakeup::~Wakeup() {
  sem_destroy(static_cast<sem_t*>(sem_));
  delete static_cast<sem_t*>(sem_);
}
void Wakeup::post() {
  std::int64_t expected = 0;
  first_post_ns_.compare_exchange_strong(expected, mono_ns(), std::memory_order_acq_rel);
  sem_post(static_cast<sem_t*>(sem_));
}
bool Wakeup::wait_for_ms(int timeout_ms) {
  const std::int64_t t = mono_ns() + static_cast<std::int64_t>(timeout_ms) * 1000000LL;
  timespec ts{};
  // sem_timedwait takes CLOCK_REALTIME; use the monotonic variant (glibc ≥ 2.30).
  ts.tv_sec = static_cast<time_t>(t / 1000000000LL);
  ts.tv_nsec = static_cast<long>(t % 1000000000LL);
  while (true) {
    const int r = sem_clockwait(static_cast<sem_t*>(sem_), CLOCK_MONOTONIC, &ts);
    if (r == 0) return true;
    if (errno != EINTR) return false;
  }
}

// A flight thread's accounting from the end of its first job (start) to its exit: the major page
// faults it took (getrusage per thread) and, when the probe is linked, its heap allocations.
class RealtimeScheduler::AfterStart {
 public:
  AfterStart(std::atomic<std::int64_t>& faults, std::atomic<std::int64_t>& allocations)
      : faults_(faults), allocations_(allocations) {}
  ~AfterStart() {
    if (!started_) return;
    faults_.fetch_add(major_faults() - faults_at_start_);
    if (util::alloc_probe_linked()) allocations_.fetch_add(static_cast<std::int64_t>(spheres_alloc_probe_this_thread() - allocations_at_start_));
  }
  /// Called after every job; only the first call counts.
  void job_done() {
    if (started_) return;
    started_ = true;
    faults_at_start_ = major_faults();
    watch_.emplace();
    if (util::alloc_probe_linked()) allocations_at_start_ = spheres_alloc_probe_this_thread();
  }

 private:
  static std::int64_t major_faults() {
    rusage ru{};
    getrusage(RUSAGE_THREAD, &ru);
    return ru.ru_majflt;
  }
  std::atomic<std::int64_t>& faults_;
  std::atomic<std::int64_t>& allocations_;
  std::uint64_t allocations_at_start_ = 0;
  bool started_ = false;
  std::int64_t faults_at_start_ = 0;
  std::optional<util::WatchAllocations> watch_;
};

RealtimeScheduler::RealtimeScheduler(const hal::Clock& clock, hal::SteppedHardware* plant,
                                     std::vector<VehicleTasks*> vehicles, Wakeup& w)
    : clock_(clock), plant_(plant), vehicles_(std::move(vehicles)), pads_wakeup_(w) {}

RealtimeScheduler::~RealtimeScheduler() = default;

hal::Millis RealtimeScheduler::hw_now() const { return clock_.now_ms(); }

// Releases a task let pass after an overrun: in its timing figures and in the vehicle's telemetry.
void RealtimeScheduler::skipped(VehicleTasks& v, TaskId id, std::uint64_t periods) {
  if (periods == 0) return;
  v.timing(id).skip_periods(periods);
  v.on_skipped(id, periods);
}

// A flight thread, its priority set, waits here until run() has fixed the epoch.
void RealtimeScheduler::wait_for_start() {
  ready_.fetch_add(1);
  while (!go_.load(std::memory_order_acquire)) sleep_until_ns(mono_ns() + 100000LL);
}

void RealtimeScheduler::set_priority(TaskId, int fifo_priority, int nice) {
  sched_param sp{};
  sp.sched_priority = fifo_priority;
  if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
    fifo_failed_.store(true);
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), nice);
  }
}

void RealtimeScheduler::run(hal::Millis max_ms, const std::function<bool()>& stop) {
  report_ = RealtimeReport{};
  report_.memory_locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  int dma_fd = open("/dev/cpu_dma_latency", O_WRONLY);
  if (dma_fd >= 0) {
    const std::int32_t zero = 0;
    report_.dma_latency_held = write(dma_fd, &zero, sizeof(zero)) == static_cast<ssize_t>(sizeof(zero));
  }
  running_.store(true);
  go_.store(false);
  ready_.store(0);
  fifo_failed_.store(false);
  major_faults_.store(0);
  for (auto& a : allocations_) a.store(0);
  if (trace_) trace_->size = 0;
  const std::uint64_t allocations_before = util::alloc_probe_linked() ? spheres_alloc_probe_watched() : 0;
  error_ = nullptr;
  std::vector<std::thread> threads;
  if (plant_) threads.emplace_back([this] { guarded(&RealtimeScheduler::plant_loop); });
  threads.emplace_back([this] { guarded(&RealtimeScheduler::propulsion_loop); });
  threads.emplace_back([this] { guarded(&RealtimeScheduler::pads_loop); });
  threads.emplace_back([this] { guarded(&RealtimeScheduler::control_loop); });
  threads.emplace_back([this] { guarded(&RealtimeScheduler::background_loop); });
  // Time starts once every thread exists and has its priority: creating a thread under
  // mlockall(MCL_FUTURE) faults in its whole stack (milliseconds each), which would otherwise
  // count as the first jobs' lateness.
  while (ready_.load() < static_cast<int>(threads.size())) sleep_until_ns(mono_ns() + 100000LL);
  epoch_ns_ = fixed_epoch_ns_ != 0 ? fixed_epoch_ns_ : mono_ns();
  go_.store(true, std::memory_order_release);

  const std::int64_t t_end = epoch_ns_ + max_ms * 1000000LL;
  try {
    while (running_.load() && mono_ns() < t_end && !(stop && stop())) sleep_until_ns(mono_ns() + 10000000LL);
  } catch (...) {  // e.g. a telemetry file that cannot be written: the threads must still be joined
    fail(std::current_exception());
  }
  running_.store(false);
  pads_wakeup_.post();
  for (auto& t : threads) t.join();
  if (dma_fd >= 0) close(dma_fd);
  if (report_.memory_locked) munlockall();
  report_.fifo = !fifo_failed_.load();
  report_.major_faults_after_start = major_faults_.load();
  if (util::alloc_probe_linked())
    report_.allocations_after_start = static_cast<std::int64_t>(spheres_alloc_probe_watched() - allocations_before);
  for (std::size_t k = 0; k < allocations_.size(); ++k) report_.allocations_by_task[k] = allocations_[k].load();
  if (!report_.fifo)
    report_.notice = "SCHED_FIFO not permitted here: tasks ran at nice levels (timing is not real-time grade)";
  if (error_) std::rethrow_exception(error_);
}

void RealtimeScheduler::guarded(void (RealtimeScheduler::*loop)()) {
  try {
    (this->*loop)();
  } catch (...) {
    fail(std::current_exception());
  }
}

void RealtimeScheduler::fail(std::exception_ptr e) {
  {
    const std::lock_guard<std::mutex> lock(error_mutex_);
    if (!error_) error_ = std::move(e);
  }
  running_.store(false);
  pads_wakeup_.post();
}

void RealtimeScheduler::plant_loop() {
  set_priority(TaskId::Propulsion, kPlantFifoPriority, -20);
  wait_for_start();
  // Phase: the plant steps from tick k to k + 1 at half past wall millisecond k, and the flight
  // tasks run on the whole milliseconds. So the propulsion tick of millisecond k reads k as the
  // hardware time and its valve command (at_ms = k) reaches the plant before the step that
  // integrates [k, k + 1] — the lockstep's order (hardware step, then the tasks of that ms) with
  // half a millisecond of slack for wake-up jitter, instead of a race between two threads that
  // wake at the same instant and apply a command now in this step, now in the next.
  constexpr std::int64_t kPhaseNs = 500000;
  const hal::Millis t0 = plant_->now_ms();
  std::int64_t deadline = epoch_ns_ + kPhaseNs;
  while (running_.load(std::memory_order_acquire)) {
    sleep_until_ns(deadline);
    deadline += 1000000LL;
    // Real time: the plant keeps up with the wall clock, catching up after a stall.
    while (running_.load(std::memory_order_relaxed) &&
           (plant_->now_ms() - t0) * 1000000LL + kPhaseNs <= mono_ns() - epoch_ns_) {
      plant_->step_1ms();
    }
  }
}

void RealtimeScheduler::propulsion_loop() {
  const auto& pr = kPriorityTable[static_cast<std::size_t>(TaskId::Propulsion)];
  set_priority(TaskId::Propulsion, pr.fifo_priority, pr.nice);
  wait_for_start();
  AfterStart after_start(major_faults_, allocations_[static_cast<std::size_t>(TaskId::Propulsion)]);
  std::int64_t deadline = epoch_ns_;
  while (running_.load(std::memory_order_acquire)) {
    deadline += 1000000LL;
    sleep_until_ns(deadline);
    const std::int64_t start = mono_ns();
    if (trace_ && trace_->size < trace_->lateness_us.size()) {
      trace_->release_ms[trace_->size] = static_cast<std::int32_t>((deadline - epoch_ns_) / 1000000LL);
      trace_->lateness_us[trace_->size] = static_cast<std::int32_t>(std::min<std::int64_t>((start - deadline) / 1000, INT32_MAX));
      ++trace_->size;
    }
    const hal::Millis now = hw_now();
    for (VehicleTasks* v : vehicles_) {
      if (hook_) hook_(TaskId::Propulsion, v->sphere_id());
      v->propulsion_task(now);
    }
    const std::int64_t end = mono_ns();
    const bool overrun = end > deadline + 1000000LL || end - start > pr.budget_us * 1000LL;
    for (VehicleTasks* v : vehicles_) {
      v->timing(TaskId::Propulsion).record(start - deadline, end - start, overrun);
      if (overrun) v->on_overrun(TaskId::Propulsion);
    }
    after_start.job_done();
    if (end > deadline + 1000000LL) {  // skip the missed ticks: the next tick charges their time at once
      const std::int64_t latest = end - (end - epoch_ns_) % 1000000LL;
      for (VehicleTasks* v : vehicles_) skipped(*v, TaskId::Propulsion, static_cast<std::uint64_t>((latest - deadline) / 1000000LL));
      deadline = latest;
    }
  }
}

void RealtimeScheduler::pads_loop() {
  const auto& pr = kPriorityTable[static_cast<std::size_t>(TaskId::Pads)];
  set_priority(TaskId::Pads, pr.fifo_priority, pr.nice);
  wait_for_start();
  AfterStart after_start(major_faults_, allocations_[static_cast<std::size_t>(TaskId::Pads)]);
  while (running_.load(std::memory_order_acquire)) {
    if (!pads_wakeup_.wait_for_ms(20)) continue;
    while (pads_wakeup_.wait_for_ms(0)) {  // collapse queued posts: one job drains everything
    }
    const std::int64_t posted = pads_wakeup_.first_post_ns();
    pads_wakeup_.clear_first_post();
    const std::int64_t start = mono_ns();
    const hal::Millis now = hw_now();
    for (VehicleTasks* v : vehicles_) {
      if (!v->pads_has_work()) continue;
      if (hook_) hook_(TaskId::Pads, v->sphere_id());
      const std::int64_t t0 = mono_ns();
      v->pads_task(now);
      const std::int64_t t1 = mono_ns();
      // Overrun: over budget, or the event waited past an IMU period (10 ms) for its job to end.
      const bool overrun = t1 - t0 > pr.budget_us * 1000LL || (posted > 0 && t1 - posted > 10000000LL);
      v->timing(TaskId::Pads).record(posted > 0 ? start - posted : 0, t1 - t0, overrun);
      if (overrun) v->on_overrun(TaskId::Pads);
    }
    after_start.job_done();
  }
}

void RealtimeScheduler::control_loop() {
  const auto& pr = kPriorityTable[static_cast<std::size_t>(TaskId::Control)];
  set_priority(TaskId::Control, pr.fifo_priority, pr.nice);
  wait_for_start();
  std::vector<std::int64_t> next(vehicles_.size(), epoch_ns_);
  AfterStart after_start(major_faults_, allocations_[static_cast<std::size_t>(TaskId::Control)]);
  while (running_.load(std::memory_order_acquire)) {
    const std::int64_t wake = *std::min_element(next.begin(), next.end());
    sleep_until_ns(wake);
    for (std::size_t i = 0; i < vehicles_.size(); ++i) {
      if (mono_ns() < next[i]) continue;
      VehicleTasks& v = *vehicles_[i];
      const std::int64_t start = mono_ns();
      if (hook_) hook_(TaskId::Control, v.sphere_id());
      v.control_task(hw_now());
      const std::int64_t end = mono_ns();
      const std::int64_t period = static_cast<std::int64_t>(v.control_period_ms()) * 1000000LL;
      const bool overrun = end > next[i] + period || end - start > pr.budget_us * 1000LL;
      v.timing(TaskId::Control).record(start - next[i], end - start, overrun);
      if (overrun) v.on_overrun(TaskId::Control);
      next[i] += period;
      if (next[i] <= end) {  // skip the releases the job overran instead of running them back to back
        const std::int64_t missed = (end - next[i]) / period + 1;
        next[i] += missed * period;
        skipped(v, TaskId::Control, static_cast<std::uint64_t>(missed));
      }
      after_start.job_done();
    }
  }
}

void RealtimeScheduler::background_loop() {
  const auto& pr = kPriorityTable[static_cast<std::size_t>(TaskId::Background)];
  set_priority(TaskId::Background, pr.fifo_priority, pr.nice);
  wait_for_start();
  AfterStart after_start(major_faults_, allocations_[static_cast<std::size_t>(TaskId::Background)]);
  const std::int64_t period = static_cast<std::int64_t>(pr.period_ms) * 1000000LL;
  std::int64_t deadline = epoch_ns_;
  while (running_.load(std::memory_order_acquire)) {
    deadline += period;
    sleep_until_ns(deadline);
    const std::int64_t start = mono_ns();
    for (VehicleTasks* v : vehicles_) {
      if (hook_) hook_(TaskId::Background, v->sphere_id());
      v->background_task(hw_now());
    }
    const std::int64_t end = mono_ns();
    const bool overrun = end > deadline + period || end - start > pr.budget_us * 1000LL;
    for (VehicleTasks* v : vehicles_) {
      v->timing(TaskId::Background).record(start - deadline, end - start, overrun);
      if (overrun) v->on_overrun(TaskId::Background);
    }
    if (end > deadline + period) {  // skip the releases the job overran
      const std::int64_t latest = end - (end - epoch_ns_) % period;  // the last release at or before `end`
      for (VehicleTasks* v : vehicles_) skipped(*v, TaskId::Background, static_cast<std::uint64_t>((latest - deadline) / period));
      deadline = latest;
    }
    after_start.job_done();
  }
}

}  // namespace spheres::exec
