#include "child_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <thread>
#include <vector>

extern char** environ;

namespace spheres::app {

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const std::string& stdout_path) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, stdout_path.empty() ? "/dev/null" : stdout_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);  // a group of its own, id = its PID
  const int rc = posix_spawnp(&pid_, args[0], &fa, &attr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error("cannot start " + argv[0]);
  }
}

ChildProcess::~ChildProcess() { stop(); }

namespace {
// True once `pid` has exited; it stays a zombie (WNOWAIT), so neither its PID nor its group id can
// be taken by another process before the group is signalled and the leader reaped.
bool exited(pid_t pid) {
  siginfo_t info{};
  return waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid;
}
}  // namespace

int ChildProcess::wait(double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  auto left_ms = [&end] {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now()).count();
    return static_cast<int>(std::clamp<long long>(left, 0, 1000));
  };
  // A pidfd turns readable the moment the process exits (it stays a zombie until poll() reaps
  // it), so the wait ends then, not at the next turn of a sleep loop: bench speed times whole
  // processes with it (a 20 ms loop made every figure a multiple of 20 ms).
  const int fd = static_cast<int>(syscall(SYS_pidfd_open, pid_, 0));
  if (fd >= 0) {
    for (;;) {
      if (poll()) break;
      const int ms = left_ms();
      if (ms <= 0) break;
      pollfd p{fd, POLLIN, 0};
      ::poll(&p, 1, ms);  // EINTR or a timeout: look again
    }
    close(fd);
  } else {  // no pidfd (a kernel before 5.3): look every millisecond
    while (!poll() && left_ms() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (poll()) return status_;
  stop();
  return status_;
}

bool ChildProcess::poll() {
  if (reaped_) return true;
  if (!exited(pid_)) return false;
  kill(-pid_, SIGKILL);  // workers the leader left behind, if any (its group)
  int st = 0;
  waitpid(pid_, &st, 0);
  reaped_ = true;
  status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return true;
}

void ChildProcess::stop() {
  if (pid_ <= 0 || reaped_) return;
  kill(-pid_, SIGTERM);
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (!exited(pid_) && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(-pid_, SIGKILL);  // the group: whatever of it is still there
  int st = 0;
  waitpid(pid_, &st, 0);
  reaped_ = true;
  status_ = -1;
}

bool on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::string p = path;
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t colon = p.find(':', start);
    const std::string dir = p.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    if (!dir.empty() && access((std::filesystem::path(dir) / program).c_str(), X_OK) == 0) return true;
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return false;
}

std::string self_exe() {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find this program's path (/proc/self/exe)");
  return p.string();
}

std::string sibling_program(const std::string& name, const char* env_dir) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* dir = std::getenv(env_dir)) candidates.push_back(fs::path(dir) / name);
  std::error_code ec;
  const fs::path own = fs::read_symlink("/proc/self/exe", ec).parent_path();
  if (!ec) {
    candidates.push_back(own / name);
    candidates.push_back(own.parent_path() / name / name);
  }
  for (const fs::path& c : candidates)
    if (fs::is_regular_file(c, ec) && access(c.c_str(), X_OK) == 0) return c.string();
  if (on_path(name)) return name;
  throw std::runtime_error("cannot find " + name + " (looked in $" + env_dir + ", " + own.string() + ", " +
                           (own.parent_path() / name).string() + " and PATH)");
}

std::string sphere_hil_program() { return sibling_program("sphere_hil", "SPHERES_HIL_BIN"); }

}  // namespace spheres::app
