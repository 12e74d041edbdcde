// Include in exactly one .cpp of a test executable: the counting global operator new/delete.
#pragma once

#include <cstdlib>
#include <new>

#include "alloc_guard.hpp"

// GCC cannot see that these new/delete pairs match (both are malloc/free here).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (spheres::test::AllocCounter::armed().load(std::memory_order_relaxed)) ++spheres::test::AllocCounter::count();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop
