// hilnode::exit_on_teardown_failure: once a peer has vanished, a std::terminate (an exception out
// of a destructor, as Fast DDS 2.9's shared-memory teardown throws on a lock a killed process
// held) ends the node with the exit code it would have had and one line saying why, not an abort.
// Each case runs in a forked child, which the test waits for by its PID.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "node_options.hpp"
#include "process.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;

namespace {

struct ThrowsOnDestruction {
  // What Fast DDS's port destructor does when its lock times out: the exception leaves a
  // destructor (noexcept(false) here only so the compiler lets it through to std::terminate
  // the way an implicitly noexcept one does at run time).
  ~ThrowsOnDestruction() noexcept(false) {
    throw std::runtime_error("Interprocess mutex timeout when locking. Possible deadlock: owner died without unlocking?");
  }
};

[[noreturn]] void terminate_from_noexcept() noexcept {
  { ThrowsOnDestruction t; }
  std::abort();  // not reached: the destructor's exception in a noexcept function terminates first
}

struct ChildEnd {
  bool exited = false;
  int code = -1;
  int signal = 0;
  std::string err;
};

/// Forks; the child redirects stderr to `err_path`, runs `body` (which must not return) and the
/// parent waits for exactly that child.
template <typename Body>
ChildEnd run_child(const std::string& err_path, Body body) {
  std::fflush(nullptr);  // nothing of the parent's buffers comes out twice
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::signal(SIGABRT, SIG_DFL);  // the child ends as a node would, without Catch's fatal-signal report
    if (!std::freopen("/dev/null", "w", stdout) || !std::freopen(err_path.c_str(), "w", stderr)) std::_Exit(99);
    body();
    std::_Exit(98);
  }
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  ChildEnd e;
  e.exited = WIFEXITED(status);
  if (e.exited) e.code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) e.signal = WTERMSIG(status);
  e.err = spheres::test::read_file(err_path);
  return e;
}

std::string scratch_file(const std::string& name) {
  return (::spheres::test::scratch_root("spheres_teardown") / name).string();
}

}  // namespace

TEST_CASE("after a peer vanished, a teardown that terminates ends the node with its exit code and one line",
          "[hil][teardown]") {
  const ChildEnd e = run_child(scratch_file("handled.err"), [] {
    spheres::hilnode::exit_on_teardown_failure("sphere_exec 2", 1);
    terminate_from_noexcept();
  });
  INFO(e.err);
  CHECK(e.exited);
  CHECK(e.code == 1);
  CHECK(e.err.find("sphere_exec 2: the DDS teardown failed after the peer vanished (Interprocess mutex timeout when "
                   "locking. Possible deadlock: owner died without unlocking?): exiting 1") != std::string::npos);

  // Another code is kept as given (the lockstep executive's 2).
  const ChildEnd two = run_child(scratch_file("two.err"), [] {
    spheres::hilnode::exit_on_teardown_failure("sphere_exec 1", 2);
    terminate_from_noexcept();
  });
  CHECK(two.exited);
  CHECK(two.code == 2);
  fs::remove_all(fs::path(scratch_file("x")).parent_path());
}

TEST_CASE("without it the same teardown aborts the node (what the handler changes)", "[hil][teardown]") {
  const ChildEnd e = run_child(scratch_file("unhandled.err"), [] { terminate_from_noexcept(); });
  INFO(e.err);
  CHECK_FALSE(e.exited);
  CHECK(e.signal == SIGABRT);
  CHECK(e.err.find("the DDS teardown failed") == std::string::npos);
  fs::remove_all(fs::path(scratch_file("x")).parent_path());
}

// hilnode::bound_teardown: once a node's results are written, a teardown that hangs (spins, as a
// secured sphere_plant's once did in Fast DDS) ends after the bound with the node's own exit code
// and one line; a teardown that finishes in time ends as it would have, without that line.
TEST_CASE("a teardown that hangs past its bound ends the node with its exit code and one line, one in time is untouched",
          "[hil][teardown]") {
  const ChildEnd hung = run_child(scratch_file("hung.err"), [] {
    spheres::hilnode::bound_teardown("sphere_plant", 1, 0.3);
    volatile bool spin = true;
    while (spin) {
    }  // the hang: never returns
  });
  INFO(hung.err);
  CHECK(hung.exited);
  CHECK(hung.code == 1);
  CHECK(hung.err.find("sphere_plant: its DDS teardown did not finish within 0.3 s of the run's end; exiting with 1") !=
        std::string::npos);

  const ChildEnd in_time = run_child(scratch_file("in_time.err"), [] {
    spheres::hilnode::bound_teardown("sphere_plant", 1, 5.0);
    std::exit(0);  // the teardown done: the program's own end (atexit, flushed files) comes first
  });
  INFO(in_time.err);
  CHECK(in_time.exited);
  CHECK(in_time.code == 0);
  CHECK(in_time.err.find("did not finish") == std::string::npos);
  fs::remove_all(fs::path(scratch_file("x")).parent_path());
}
