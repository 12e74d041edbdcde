// Allocation probe: counts heap allocations made after start by the threads
// that must not allocate. One hook for everything: it interposes malloc, calloc, realloc and the
// aligned forms (operator new, Eigen's aligned allocator and the C library all end there), or,
// under AddressSanitizer, uses the sanitizer's own allocation hook.
//
// The hook is an object library (spheres_alloc_probe, src/core/alloc_probe.cpp) linked only into
// the benchmarks and the tests. The functions are weak here, so code that reports allocations
// (the real-time scheduler) runs unchanged in a binary without the probe: alloc_probe_linked()
// then says false and the counts are unknown.
#pragma once

#include <cstdint>

extern "C" {
/// Counts (on != 0) or stops counting (0) the calling thread's allocations; nests.
__attribute__((weak)) void spheres_alloc_probe_watch_thread(int on);
/// Allocations by watched threads since the process started.
__attribute__((weak)) std::uint64_t spheres_alloc_probe_watched();
/// The calling thread's allocations while watched.
__attribute__((weak)) std::uint64_t spheres_alloc_probe_this_thread();
/// Counts every thread's allocations while armed (> 0); nests.
__attribute__((weak)) void spheres_alloc_probe_arm_all(int on);
/// Allocations of any thread made while armed, since the process started.
__attribute__((weak)) std::uint64_t spheres_alloc_probe_armed();
}

namespace spheres::util {

inline bool alloc_probe_linked() { return spheres_alloc_probe_watch_thread != nullptr; }

/// Watches the calling thread for its lifetime (no-op without the probe).
class WatchAllocations {
 public:
  WatchAllocations() {
    if (alloc_probe_linked()) spheres_alloc_probe_watch_thread(1);
  }
  ~WatchAllocations() {
    if (alloc_probe_linked()) spheres_alloc_probe_watch_thread(0);
  }
  WatchAllocations(const WatchAllocations&) = delete;
  WatchAllocations& operator=(const WatchAllocations&) = delete;
};

}  // namespace spheres::util
