// Exceptions and crashes at the plugin boundary (include/spheres/sci/plugin_boundary.hpp).
#include "spheres/sci/plugin_boundary.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <exception>
#include <mutex>

namespace spheres::sci {
namespace {

// The plugin code this thread runs: a description formatted before the call, or null. The one
// piece of state the crash handler reads. Thread-local, so that spheres flying in parallel name
// their own module; initial-exec, so that reading it in the handler is a plain load from the
// thread's static TLS block and never a call into the dynamic linker.
thread_local const char* t_running_site __attribute__((tls_model("initial-exec"))) = nullptr;

constexpr int kFatalSignals[] = {SIGSEGV, SIGBUS, SIGFPE, SIGILL};

// The dispositions the handler replaced, saved when it is installed.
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

// The handler's line, built on its stack: async-signal-safe (no strlen, no stdio, no heap), and
// written with one write(2) so that other threads' output cannot split it.
struct Line {
  char text[2048];
  std::size_t size = 0;
  void add(const char* s) {
    for (; *s != '\0' && size + 1 < sizeof text; ++s) text[size++] = *s;  // keeps room for '\n'
  }
  void write_out() {
    text[size++] = '\n';
    const char* p = text;
    while (size > 0) {
      const ssize_t w = ::write(STDERR_FILENO, p, size);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) return;
      p += w;
      size -= static_cast<std::size_t>(w);
    }
  }
};

extern "C" void on_fatal_signal(int sig, siginfo_t* info, void*) {
  const int saved_errno = errno;
  if (const char* site = t_running_site) {
    Line line;
    line.add("fatal: ");
    line.add(signal_name(sig));
    line.add(" in plugin code: ");
    line.add(site);
    line.write_out();
  }
  // Hand the signal on to what was there before (by default: die of it, with a core).
  for (std::size_t i = 0; i < 4; ++i)
    if (kFatalSignals[i] == sig) sigaction(sig, &g_previous[i], nullptr);
  errno = saved_errno;
  // A fault re-executes its instruction on return and meets the restored disposition with its
  // real siginfo; a signal sent by kill/raise is sent again (blocked here, delivered on return).
  if (info == nullptr || info->si_code <= 0) raise(sig);
}

std::mutex g_install_mutex;  // loads happen at start-up; this only orders concurrent ones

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
  // Per signal: install unless ours is already there. Someone may have replaced it since (a test
  // framework restores its predecessors after each test), so this is checked on every call.
  const std::lock_guard<std::mutex> lock(g_install_mutex);
  struct sigaction sa {};
  sa.sa_sigaction = on_fatal_signal;
  sa.sa_flags = SA_SIGINFO;
  sigemptyset(&sa.sa_mask);
  for (std::size_t i = 0; i < 4; ++i) {
    struct sigaction current {};
    sigaction(kFatalSignals[i], nullptr, &current);
    const bool ours = (current.sa_flags & SA_SIGINFO) && current.sa_sigaction == on_fatal_signal;
    if (ours) continue;
    g_previous[i] = current;
    sigaction(kFatalSignals[i], &sa, nullptr);
  }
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
