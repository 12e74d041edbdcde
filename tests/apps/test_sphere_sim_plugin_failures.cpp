// `sphere_sim run` when a plugin module fails in flight: a module that throws
// ends the run with exit 2 and one located "error:" line (it aborted with exit 134 before); a
// module that segfaults still dies of SIGSEGV, now after one line naming the plugin, the module
// and its table entry. Each run is a child process, started and reaped by its PID.
#include <signal.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "../hil_process/process.hpp"
#include "../support/private_dir.hpp"
#include "../support/temp_file.hpp"

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

using spheres::test::column_of;
using spheres::test::line_of;

std::string table_with(const std::string& module) {
  return std::string("format: spheres/1\nname: plugin-failure\ntestbed: iss\nvehicle: flight\n"
                     "simulation: {seed: 1, duration_limit: 20, gravity: zero}\nplugins: [") +
         SPHERES_TEST_PLUGIN_MISBEHAVING +
         "]\nground:\n  - {at: 0.0, cmd: power_on}\n  - {at: 0.5, cmd: enable}\n  - {at: 1.0, cmd: begin_test, test: 1}\n"
         "spheres:\n  - id: 1\n    pads_master: true\n"
         "    true_initial_state: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}\n"
         "    init: {position: [1.0, 1.0, 1.0], control_frequency: 10}\n"
         "    tests:\n      - test: 1\n        maneuvers:\n          - name: fail\n            sequence:\n"
         "              - " +
         module + "\n";
}

struct Outcome {
  int status = -1;  ///< exit code, or 128 + signal
  std::string err;  ///< stderr
};

/// `sphere_sim run TABLE --quiet` without core dumps (the shell execs sphere_sim in its place).
Outcome run(const spheres::test::PrivateDir& dir, const std::string& table, bool realtime = false) {
  std::vector<std::string> argv = {"/bin/sh", "-c", "ulimit -c 0; exec \"$0\" \"$@\"", SPHERE_SIM_EXE,
                                   "run",     table, "--quiet", "--force", "--out", dir / "out"};
  if (realtime) argv.push_back("--realtime");
  Outcome o;
  o.status = spheres::test::run(argv, dir / "stdout", dir / "stderr", std::chrono::seconds(120));
  o.err = spheres::test::read_file(dir / "stderr");
  return o;
}

std::vector<std::string> lines_starting(const std::string& text, const std::string& prefix) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) out.push_back(line);
  return out;
}

std::string place(const std::string& table, const std::string& text, const std::string& needle) {
  return table + ":" + std::to_string(line_of(text, needle)) + ":" + std::to_string(column_of(text, needle));
}

/// The plugin as messages name it: resolved.
std::string plugin() { return std::filesystem::canonical(SPHERES_TEST_PLUGIN_MISBEHAVING).string(); }

}  // namespace

TEST_CASE("run: a plugin module that throws in step ends the run with exit 2 and one located error line",
          "[apps][run][plugin]") {
  spheres::test::PrivateDir dir;
  const std::string module = "fixture_throw_step: {what: other}";
  const std::string text = table_with(module);
  const std::string table = dir.write("throw.yaml", text);
  // In lockstep, and in real time, where it is thrown in the control thread: the scheduler stops
  // and joins every thread and hands the error back (it used to end in std::terminate, exit 134).
  for (const bool realtime : {false, true}) {
    INFO((realtime ? "--realtime" : "lockstep"));
    const Outcome o = run(dir, table, realtime);
    INFO(o.err);
    REQUIRE(o.status == 2);
    const auto errors = lines_starting(o.err, "error: ");
    REQUIRE(errors.size() == 1);
    REQUIRE(errors[0] == "error: " + place(table, text, module) + ": module 'fixture_throw_step' of plugin '" + plugin() +
                             "' threw in step: an exception that is not a std::exception");
    const std::string summary = spheres::test::read_file(dir / "out/summary.json");
    REQUIRE(summary.find("\"error\": ") != std::string::npos);
  }
}

TEST_CASE("run: a plugin module that segfaults dies of SIGSEGV after one line naming plugin, module and place",
          "[apps][run][plugin]") {
  spheres::test::PrivateDir dir;
  struct Case {
    std::string module;
    std::string site;  ///< what the line says was running
  };
  for (const Case& c : {Case{"fixture_crash: {during: step}", "module 'fixture_crash'"},
                        Case{"fixture_crash: {during: factory}", "factory of module 'fixture_crash'"}}) {
    INFO(c.module);
    const std::string text = table_with(c.module);
    const std::string table = dir.write("crash.yaml", text);
    const Outcome o = run(dir, table);
    INFO(o.err);
    // The handler hands the signal on to the one installed before it: the default (the process
    // dies of SIGSEGV), or under AddressSanitizer ASan's own, which reports and aborts.
    if (kSanitized) REQUIRE((o.status == 128 + SIGABRT || o.status == 1));
    else REQUIRE(o.status == 128 + SIGSEGV);
    const auto fatal = lines_starting(o.err, "fatal: ");
    REQUIRE(fatal.size() == 1);
    REQUIRE(fatal[0] == "fatal: SIGSEGV in plugin code: " + c.site + " of plugin '" + plugin() + "' at " +
                            place(table, text, c.module));
  }
}
