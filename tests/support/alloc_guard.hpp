// Heap-allocation guard for tests, on the one allocation probe (spheres/util/alloc_probe.hpp,
// linked into every test executable): while a guard lives, every allocation of any thread —
// malloc, calloc, realloc, aligned forms, every operator new — is counted. A real-time path
// under test must leave the count at zero.
#pragma once

#include <cstddef>

#include "spheres/util/alloc_probe.hpp"

namespace spheres::test {

class AllocGuard {
 public:
  AllocGuard() : start_(spheres_alloc_probe_armed()) { spheres_alloc_probe_arm_all(1); }
  ~AllocGuard() { spheres_alloc_probe_arm_all(0); }
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;
  std::size_t allocations() const { return static_cast<std::size_t>(spheres_alloc_probe_armed() - start_); }

 private:
  std::uint64_t start_;
};

/// Counts only the calling thread's allocations while it lives (the producer side of a queue, a
/// flight task), whatever other threads — a writer, the sanitizer's own — do meanwhile.
class ThreadAllocGuard {
 public:
  ThreadAllocGuard() : start_(spheres_alloc_probe_this_thread()) { spheres_alloc_probe_watch_thread(1); }
  ~ThreadAllocGuard() { spheres_alloc_probe_watch_thread(0); }
  ThreadAllocGuard(const ThreadAllocGuard&) = delete;
  ThreadAllocGuard& operator=(const ThreadAllocGuard&) = delete;
  std::size_t allocations() const { return static_cast<std::size_t>(spheres_alloc_probe_this_thread() - start_); }

 private:
  std::uint64_t start_;
};

}  // namespace spheres::test
