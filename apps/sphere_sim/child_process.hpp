// A helper process a benchmark starts and stops itself (stress-ng, cyclictest): spawned in a
// process group of its own whose id is its PID, so stop() signals exactly what this object
// started (the process and the workers it forked), never anything found by name.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace spheres::app {

class ChildProcess {
 public:
  /// Starts argv[0] (looked up on PATH) with its stdout to `stdout_path` ("" : /dev/null) and
  /// stderr to /dev/null. Throws std::runtime_error naming the program when it cannot start.
  ChildProcess(const std::vector<std::string>& argv, const std::string& stdout_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  /// Waits for the process to exit by itself, at most `timeout_s`; then stops it. Returns its exit
  /// status (-1 if it had to be stopped or died of a signal).
  int wait(double timeout_s);
  /// Without waiting: true once the process has exited (it is then reaped; status() gives its exit
  /// status, -1 if it died of a signal).
  bool poll();
  int status() const { return status_; }
  /// SIGTERM to its process group, SIGKILL after 2 s, then reaps it. Idempotent.
  void stop();

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
  int status_ = -1;
};

/// This program's own path (/proc/self/exe), for running itself again (campaign, bench speed).
/// Throws std::runtime_error when it cannot be read.
std::string self_exe();

/// True when `program` is an executable on PATH.
bool on_path(const std::string& program);

/// sphere_hil for the commands that fly over the HIL (bench jitter --hil, campaign --hil):
/// $SPHERES_HIL_BIN/sphere_hil, next to this sphere_sim (installed: the same bin/), the build
/// tree's ../sphere_hil/sphere_hil, then PATH; throws std::runtime_error naming where it looked.
std::string sphere_hil_program();
/// A program of this project beside the running one: $ENV_DIR/name, this program's folder, the
/// build tree's apps/<name>/<name>, then PATH. Throws naming the places looked in.
std::string sibling_program(const std::string& name, const char* env_dir);

}  // namespace spheres::app
