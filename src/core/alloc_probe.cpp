// The allocation probe's hook (spheres/util/alloc_probe.hpp). Counting only: every allocation is
// served by the C library's allocator (or the sanitizer's). The counters are lock-free atomics and
// the per-thread flags are initial-exec TLS of the executable, so the hook itself never allocates
// and never recurses.
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "spheres/util/alloc_probe.hpp"

namespace {
std::atomic<std::uint64_t> g_watched{0};
std::atomic<std::uint64_t> g_armed_count{0};
std::atomic<int> g_arm_all{0};
thread_local int t_watch = 0;
thread_local std::uint64_t t_count = 0;

inline void count() {
  if (t_watch > 0) {
    g_watched.fetch_add(1, std::memory_order_relaxed);
    ++t_count;
  }
  if (g_arm_all.load(std::memory_order_relaxed) > 0) g_armed_count.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void spheres_alloc_probe_watch_thread(int on) { t_watch += on ? 1 : -1; }
std::uint64_t spheres_alloc_probe_watched() { return g_watched.load(); }
std::uint64_t spheres_alloc_probe_this_thread() { return t_count; }
void spheres_alloc_probe_arm_all(int on) { g_arm_all.fetch_add(on ? 1 : -1); }
std::uint64_t spheres_alloc_probe_armed() { return g_armed_count.load(); }
}

#if defined(__SANITIZE_ADDRESS__)
// From <sanitizer/allocator_interface.h> (not installed on Debian): the sanitizer calls the hook on
// every allocation it serves, whichever function asked for it.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_malloc(const volatile void*, std::size_t) { count(); }
void on_free(const volatile void*) {}
const int g_installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace
#else
// glibc's own entry points: the executable's definitions below take precedence over libc's for
// every caller (libstdc++'s operator new included) and forward to these.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
  count();
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  count();
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return 22;  // EINVAL
  count();
  void* p = __libc_memalign(alignment, n);
  if (!p) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#endif
