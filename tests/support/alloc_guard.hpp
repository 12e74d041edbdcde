// Heap-allocation hook for tests: replaces the global operator new/delete in the test executable
// that includes alloc_guard_impl (one translation unit), counting allocations while armed.
// AllocGuard arms it for a scope; a real-time path under test must leave the count at zero.
#pragma once

#include <atomic>
#include <cstddef>

namespace spheres::test {

struct AllocCounter {
  static std::atomic<bool>& armed() {
    static std::atomic<bool> a{false};
    return a;
  }
  static std::atomic<std::size_t>& count() {
    static std::atomic<std::size_t> c{0};
    return c;
  }
};

class AllocGuard {
 public:
  AllocGuard() {
    AllocCounter::count().store(0);
    AllocCounter::armed().store(true);
  }
  ~AllocGuard() { AllocCounter::armed().store(false); }
  std::size_t allocations() const { return AllocCounter::count().load(); }
};

}  // namespace spheres::test
