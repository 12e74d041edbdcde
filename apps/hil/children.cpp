#include "children.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <thread>

namespace spheres::hilnode {

Child& Children::start(const std::string& name, const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot start " + name + ": " + std::strerror(errno));
  if (pid == 0) {
    // Child: go when the parent goes (even on SIGKILL), and not before it is asked if the parent
    // already went between fork and prctl.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);
    setpgid(0, 0);  // a terminal's ^C reaches sphere_hil only: it decides, and stops the children
    execv(args[0], args.data());
    _exit(127);
  }
  children_.push_back(Child{name, pid, false, 0, argv, false});
  return children_.back();
}

int Children::poll() {
  int running = 0;
  for (Child& c : children_) {
    if (c.exited) continue;
    int st = 0;
    const pid_t r = waitpid(c.pid, &st, WNOHANG);
    if (r == c.pid) {
      c.exited = true;
      c.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    } else {
      ++running;
    }
  }
  return running;
}

void Children::stop_all(std::chrono::milliseconds grace) {
  if (poll() == 0) return;
  for (Child& c : children_)
    if (!c.exited) kill(c.pid, SIGTERM);
  const auto until = std::chrono::steady_clock::now() + grace;
  while (poll() > 0 && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  for (Child& c : children_)
    if (!c.exited) kill(c.pid, SIGKILL);
  while (poll() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

Child* Children::find(const std::string& name) {
  for (auto it = children_.rbegin(); it != children_.rend(); ++it)
    if (it->name == name) return &*it;
  return nullptr;
}

bool Children::kill_hard(const std::string& name) {
  Child* c = find(name);
  if (!c || c->exited) return false;
  c->killed = true;
  return kill(c->pid, SIGKILL) == 0;
}

std::string own_directory() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

std::string find_program(const std::string& name) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  if (const char* dir = std::getenv("SPHERES_HIL_BIN")) candidates.push_back(fs::path(dir) / name);
  const fs::path own = own_directory();
  candidates.push_back(own / name);
  candidates.push_back(own.parent_path() / name / name);  // build tree: apps/<name>/<name>
  for (const fs::path& c : candidates)
    if (fs::exists(c) && access(c.c_str(), X_OK) == 0) return c.string();
  throw std::runtime_error("cannot find " + name + " (looked in $SPHERES_HIL_BIN, " + own.string() + ", " +
                           (own.parent_path() / name).string() + ")");
}

}  // namespace spheres::hilnode
