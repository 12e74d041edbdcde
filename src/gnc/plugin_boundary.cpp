// Exceptions and crashes at the plugin boundary (include/spheres/sci/plugin_boundary.hpp).
#include "spheres/sci/plugin_boundary.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <exception>

namespace spheres::sci {
namespace {

// The plugin code this thread runs: a description formatted before the call, or null. The one
// piece of state the crash handler reads. Thread-local, so that spheres flying in parallel name
// their own module; initial-exec, so that reading it in the handler is a plain load from the
// thread's static TLS block and never a call into the dynamic linker.
thread_local const char* t_running_site __attribute__((tls_model("initial-exec"))) = nullptr;

constexpr int kFatalSignals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL};

// The dispositions the handler replaced, filled once before it is installed.
struct sigaction g_previous[4];

const char* signal_name(int sig) {
  switch (sig) {
    case SIGSEGV: return "SIGSEGV";
    case SIGBUS: return "SIGBUS";
    case SIGFPE: return "SIGFPE";
    case SIGILL: return "SIGILL";
    default: return "fatal signal";
  }
}

// write(2) until done; async-signal-safe (no strlen, no stdio).
void write_text(const char* s) {
  std::size_t n = 0;
  while (s[n] != '\0') ++n;
  while (n > 0) {
    const ssize_t w = ::write(STDERR_FILENO, s, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return;
    s += w;
    n -= static_cast<std::size_t>(w);
  }
}

extern "C" void on_fatal_signal(int sig, siginfo_t* info, void*) {
  const int saved_errno = errno;
  if (const char* site = t_running_site) {
    write_text("fatal: ");
    write_text(signal_name(sig));
    write_text(" in plugin code: ");
    write_text(site);
    write_text("\n");
  }
  // Hand the signal on to what was there before (by default: die of it, with a core).
  for (std::size_t i = 0; i < 4; ++i)
    if (kFatalSignals[i] == sig) sigaction(sig, &g_previous[i], nullptr);
  errno = saved_errno;
  // A fault re-executes its instruction on return and meets the restored disposition with its
  // real siginfo; a signal sent by kill/raise is sent again (blocked here, delivered on return).
  if (info == nullptr || info->si_code <= 0) raise(sig);
}

bool install_once() {
  struct sigaction sa {};
  sa.sa_sigaction = on_fatal_signal;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  for (std::size_t i = 0; i < 4; ++i) sigaction(kFatalSignals[i], nullptr, &g_previous[i]);
  for (std::size_t i = 0; i < 4; ++i) sigaction(kFatalSignals[i], &sa, nullptr);
  return true;
}

}  // namespace

std::string current_exception_text() {
  try {
    throw;
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "an exception that is not a std::exception";
  }
}

void install_plugin_crash_handler() {
  static const bool installed = install_once();  // thread-safe, once per process
  (void)installed;
}

PluginCallScope::PluginCallScope(const char* site) noexcept : previous_(t_running_site) {
  t_running_site = site;
  // The handler runs on this thread: the store must be in place before the plugin's code runs.
  std::atomic_signal_fence(std::memory_order_seq_cst);
}

PluginCallScope::~PluginCallScope() {
  std::atomic_signal_fence(std::memory_order_seq_cst);
  t_running_site = previous_;
}

const char* running_plugin_site() noexcept { return t_running_site; }

}  // namespace spheres::sci
