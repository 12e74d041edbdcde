// Sequence lock for one writer and any number of readers of a small trivially-copyable value:
// the writer never waits, a reader retries while a write is in progress. Used to publish data
// from a higher-priority task to lower ones (docs/DESIGN.md §3: no lock an interrupt task can block on).
#pragma once

#include <time.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace spheres::util {

template <typename T>
class SeqLock {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  void store(const T& value) {
    const std::uint32_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);  // odd: writing
    std::atomic_thread_fence(std::memory_order_release);
    std::memcpy(&data_, &value, sizeof(T));
    std::atomic_thread_fence(std::memory_order_release);
    seq_.store(s + 2, std::memory_order_release);
  }
  T load() const {
    std::uint32_t version = 0;
    return load(version);
  }
  /// As load(), and `version` gets the version of the value read: while version() still returns
  /// it, the value is the same, so a reader that polls often can skip the copy.
  T load(std::uint32_t& version) const {
    T out;
    for (unsigned spins = 0;; ++spins) {
      const std::uint32_t s0 = seq_.load(std::memory_order_acquire);
      if (s0 & 1U) {
        // A write in progress. Under SCHED_FIFO a reader of higher priority that preempted the
        // writer on its core would spin for ever (the writer never runs again there), so after a
        // few hundred tries it sleeps a microsecond, which lets the writer finish. A write copies a
        // few hundred bytes: a reader that does not preempt its writer never gets here.
        if (spins >= 256) backoff();
        continue;
      }
      std::memcpy(&out, &data_, sizeof(T));
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s0) {
        version = s0;
        return out;
      }
    }
  }
  /// The number of stores begun so far (odd while one is in progress).
  std::uint32_t version() const { return seq_.load(std::memory_order_acquire); }

 private:
  static void backoff() {
    timespec ts{0, 1000};
    nanosleep(&ts, nullptr);
  }
  std::atomic<std::uint32_t> seq_{0};
  T data_{};
};

}  // namespace spheres::util
