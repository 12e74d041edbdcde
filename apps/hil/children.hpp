// The processes sphere_hil (and sphere_ctl --view) start, stopped by PID only (never by name):
// each child is started with PR_SET_PDEATHSIG = SIGTERM, so it goes even when its parent is killed
// with SIGKILL, and stop_all() sends SIGTERM, waits, then SIGKILL to whatever is left, reaping
// every one.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace spheres::hilnode {

struct Child {
  std::string name;      ///< "sphere_plant", "sphere_exec 2", ...
  pid_t pid = -1;
  bool exited = false;
  int status = 0;        ///< exit code, or 128 + signal
  std::vector<std::string> argv;  ///< how it was started (a restart starts it the same way)
  bool killed = false;   ///< sphere_hil killed it on purpose (--restart-exec): its status is no failure
};

class Children {
 public:
  ~Children() { stop_all(std::chrono::milliseconds(3000)); }
  /// fork + execv of argv[0] (a path); throws std::runtime_error when it cannot start.
  Child& start(const std::string& name, const std::vector<std::string>& argv);
  /// SIGKILL to child `name` by its PID, marked as killed on purpose; false if it is not running.
  bool kill_hard(const std::string& name);
  /// Reaps children that ended (non-blocking); returns how many are still running.
  int poll();
  /// SIGTERM to every running child, up to `grace` for them to end, then SIGKILL; reaps all.
  void stop_all(std::chrono::milliseconds grace);
  std::vector<Child>& all() { return children_; }
  /// The child of that name started last (a restarted one replaces the killed one).
  Child* find(const std::string& name);

 private:
  std::vector<Child> children_;
};

/// The directory of this executable (/proc/self/exe), for finding its siblings.
std::string own_directory();
/// The path of HIL program `name`: $SPHERES_HIL_BIN/name, then next to this executable, then the
/// build tree's apps/<name>/<name>; throws std::runtime_error when none exists.
std::string find_program(const std::string& name);

}  // namespace spheres::hilnode
