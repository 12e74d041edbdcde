// Include in exactly one .cpp of a test executable: counting replacements of every replaceable
// global operator new/delete (nothrow and aligned forms included: Catch allocates with
// new (std::nothrow), and under ASan a form left out would pair ASan's new with this free()).
#pragma once

#include <cstdlib>
#include <new>

#include "alloc_guard.hpp"

namespace spheres::test::detail {
inline void count_allocation() {
  if (AllocCounter::armed().load(std::memory_order_relaxed)) ++AllocCounter::count();
}
inline void* counted(std::size_t n) {
  count_allocation();
  return std::malloc(n ? n : 1);
}
inline void* counted_aligned(std::size_t n, std::align_val_t a) {
  count_allocation();
  const std::size_t align = static_cast<std::size_t>(a) < sizeof(void*) ? sizeof(void*) : static_cast<std::size_t>(a);
  void* p = nullptr;
  return posix_memalign(&p, align, n ? n : 1) == 0 ? p : nullptr;
}
}  // namespace spheres::test::detail

// GCC cannot see that these new/delete pairs match (both are malloc/free here).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (void* p = spheres::test::detail::counted(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return spheres::test::detail::counted(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return spheres::test::detail::counted(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  if (void* p = spheres::test::detail::counted_aligned(n, a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return spheres::test::detail::counted_aligned(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return spheres::test::detail::counted_aligned(n, a);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop
