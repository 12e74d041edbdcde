// Real-time scheduler (docs/DESIGN.md §3): one thread per task kind serving every vehicle, priorities
// from kPriorityTable (SCHED_FIFO where permitted, else nice levels, with one clear notice),
// memory locked, absolute-deadline sleeps on CLOCK_MONOTONIC, /dev/cpu_dma_latency held at 0
// while running when writable (an idle vCPU otherwise halts and wakes late: MACHINE.md). Per task:
// wake-up lateness, run time and overruns into each vehicle's TimingStats. An in-process plant, if
// given, runs in its own thread above every flight task, stepping once per millisecond.
#pragma once

#include <array>
#include <atomic>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "spheres/executive/tasks.hpp"

namespace spheres::exec {

/// Wakes a data-triggered task: post() from the producer (never blocks), wait from the task.
class Wakeup {
 public:
  Wakeup();
  ~Wakeup();
  Wakeup(const Wakeup&) = delete;
  Wakeup& operator=(const Wakeup&) = delete;
  void post();                          ///< async-signal-safe, wait-free for the caller
  bool wait_for_ms(int timeout_ms);     ///< true when posted
  std::int64_t first_post_ns() const { return first_post_ns_.load(std::memory_order_acquire); }
  void clear_first_post() { first_post_ns_.store(0, std::memory_order_release); }

 private:
  void* sem_;  // sem_t, kept out of the header
  std::atomic<std::int64_t> first_post_ns_{0};
};

struct RealtimeReport {
  bool fifo = false;             ///< SCHED_FIFO granted
  bool memory_locked = false;    ///< mlockall succeeded
  bool dma_latency_held = false; ///< /dev/cpu_dma_latency held at 0
  std::string notice;            ///< what was not permitted, said once
  /// Measured in the four flight threads from the end of each one's first job to its exit
  /// (the plant's thread is test equipment and not counted):
  std::int64_t major_faults_after_start = 0;  ///< getrusage(RUSAGE_THREAD) ru_majflt
  std::int64_t allocations_after_start = -1;  ///< -1: no allocation probe in this binary
  std::array<std::int64_t, kTaskCount> allocations_by_task{};  ///< the same, per flight thread
};

/// Lateness of every propulsion tick of a run, for plots of where the stalls fell: storage the
/// caller reserves before run() (nothing is allocated while flying); ticks beyond it are not kept.
struct LatenessTrace {
  explicit LatenessTrace(std::size_t capacity) : release_ms(capacity), lateness_us(capacity) {}
  std::vector<std::int32_t> release_ms;   ///< the tick's release, ms after the epoch
  std::vector<std::int32_t> lateness_us;  ///< its wake-up lateness
  std::size_t size = 0;
};

class RealtimeScheduler {
 public:
  /// Every task reads the onboard time from `clock`, the hardware's (stepped_hardware.hpp). `plant`,
  /// when not null, is an in-process plant this scheduler steps in real time from a thread of its
  /// own (it is then usually the clock too); null when the hardware keeps time elsewhere (the HIL
  /// substitute). `pads_wakeup` is posted by the vehicles' hardware listeners whenever PADS has work.
  RealtimeScheduler(const hal::Clock& clock, hal::SteppedHardware* plant, std::vector<VehicleTasks*> vehicles,
                    Wakeup& pads_wakeup);
  ~RealtimeScheduler();
  /// Starts the threads, returns once `stop()` is true (polled every 10 ms from the calling thread,
  /// which stays at normal priority) or `max_ms` of wall time have passed, then joins them. An
  /// exception in a job (a module that throws) or in `stop()` ends the run: every thread is
  /// stopped and joined, then the first exception is rethrown from here.
  void run(hal::Millis max_ms, const std::function<bool()>& stop);
  const RealtimeReport& report() const { return report_; }
  /// Test hook: called at the start of every job of a task (e.g. to inject a stall).
  void set_job_hook(std::function<void(TaskId, int sphere)> hook) { hook_ = std::move(hook); }
  /// The CLOCK_MONOTONIC instant of the hardware's tick 0, when the hardware keeps time elsewhere
  /// (the HIL plant on this host): the tasks' deadlines count from it, so the propulsion tick of
  /// millisecond k runs at epoch + k ms, half a millisecond before the plant steps [k, k + 1].
  /// 0 (default): the start of run().
  void set_epoch_ns(std::int64_t epoch_ns) { fixed_epoch_ns_ = epoch_ns; }
  /// Keeps each propulsion tick's lateness in `trace` (null: none).
  void set_lateness_trace(LatenessTrace* trace) { trace_ = trace; }

 private:
  void plant_loop();
  void propulsion_loop();
  void pads_loop();
  void control_loop();
  void background_loop();
  void set_priority(TaskId id, int fifo_priority, int nice);
  /// Runs one thread's loop; an exception escaping it is kept (the first one) and stops the run
  /// instead of terminating the process.
  void guarded(void (RealtimeScheduler::*loop)());
  void fail(std::exception_ptr e);
  class AfterStart;
  void wait_for_start();
  static void skipped(VehicleTasks& v, TaskId id, std::uint64_t periods);
  hal::Millis hw_now() const;

  const hal::Clock& clock_;
  hal::SteppedHardware* plant_;
  std::vector<VehicleTasks*> vehicles_;
  Wakeup& pads_wakeup_;
  std::atomic<bool> running_{false};
  std::atomic<bool> go_{false};
  std::atomic<int> ready_{0};
  std::int64_t epoch_ns_ = 0;
  std::int64_t fixed_epoch_ns_ = 0;  // CLOCK_MONOTONIC at start: the tasks' deadlines count from it
  std::function<void(TaskId, int)> hook_;
  RealtimeReport report_;
  std::atomic<bool> fifo_failed_{false};
  std::atomic<std::int64_t> major_faults_{0};
  std::array<std::atomic<std::int64_t>, kTaskCount> allocations_{};
  LatenessTrace* trace_ = nullptr;
  std::mutex error_mutex_;  // the failure path only
  std::exception_ptr error_;
};

}  // namespace spheres::exec
