// Processes for the HIL process tests: started with fork/exec, stopped by their PID only, output
// into files the test reads. Every helper has a bounded wait; a test never hangs.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <fcntl.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace spheres::test {

struct Proc {
  pid_t pid = -1;
  bool exited = false;
  int status = -1;  ///< exit code, or 128 + signal
};

/// Starts argv with stdout and stderr into files (appending nothing: truncated first), and stdin
/// from `in_file` when given.
inline Proc spawn(const std::vector<std::string>& argv, const std::string& out_file, const std::string& err_file,
                  const std::string& in_file = "") {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int o = open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o >= 0) dup2(o, 1);
    if (e >= 0) dup2(e, 2);
    if (!in_file.empty()) {
      const int i = open(in_file.c_str(), O_RDONLY);
      if (i >= 0) dup2(i, 0);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  return Proc{pid, false, -1};
}

/// Waits up to `timeout` for `p` to end; false when it is still running.
inline bool wait_for(Proc& p, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!p.exited) {
    int st = 0;
    const pid_t r = waitpid(p.pid, &st, WNOHANG);
    if (r == p.pid) {
      p.exited = true;
      p.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      break;
    }
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

/// Kills `p` (SIGKILL, by PID) if it still runs and reaps it: a test's cleanup.
inline void kill_and_reap(Proc& p) {
  if (p.pid <= 0 || p.exited) return;
  kill(p.pid, SIGKILL);
  wait_for(p, std::chrono::milliseconds(5000));
}

/// Stops `p` with SIGTERM, by PID, and after `grace` kills it: the cleanup of a sphere_hil, which
/// on SIGTERM stops its own children by PID (SIGTERM, then SIGKILL after its grace). Killed outright
/// it could not, and a child stuck where SIGTERM does not reach (its PR_SET_PDEATHSIG signal) would
/// outlive the test.
inline void stop_and_reap(Proc& p, std::chrono::milliseconds grace = std::chrono::milliseconds(15000)) {
  if (p.pid <= 0 || p.exited) return;
  kill(p.pid, SIGTERM);
  if (!wait_for(p, grace)) kill_and_reap(p);
}

/// Runs argv to its end (at most `timeout`, then killed); returns its status (-1 on timeout).
inline int run(const std::vector<std::string>& argv, const std::string& out_file, const std::string& err_file,
               std::chrono::milliseconds timeout) {
  Proc p = spawn(argv, out_file, err_file);
  if (!wait_for(p, timeout)) {
    kill_and_reap(p);
    return -1;
  }
  return p.status;
}

inline std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

/// Whether a process with this PID exists (a zombie counts: it has not been reaped).
inline bool pid_alive(pid_t pid) { return kill(pid, 0) == 0 || errno == EPERM; }

/// "started <name> (pid N)" lines sphere_hil writes to stderr: the PIDs of its children.
inline std::vector<pid_t> started_pids(const std::string& err) {
  // Parsed by hand: std::regex trips GCC 12's -Wmaybe-uninitialized under the sanitizers.
  std::vector<pid_t> out;
  std::size_t at = 0;
  while ((at = err.find("started ", at)) != std::string::npos) {
    const std::size_t eol = err.find('\n', at);
    const std::size_t pid = err.find("(pid ", at);
    at += 8;
    if (pid == std::string::npos || (eol != std::string::npos && pid > eol)) continue;
    std::size_t i = pid + 5, n = 0;
    while (i + n < err.size() && err[i + n] >= '0' && err[i + n] <= '9') ++n;
    if (n > 0 && i + n < err.size() && err[i + n] == ')') out.push_back(static_cast<pid_t>(std::stol(err.substr(i, n))));
  }
  return out;
}

}  // namespace spheres::test
