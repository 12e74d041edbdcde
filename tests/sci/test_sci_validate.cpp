// `sphere_sim validate FILE` end to end.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <sstream>
#include <string>

#include "sci_fixtures.hpp"

using namespace spheres;

namespace {

struct Result {
  int exit_code;
  std::string out;  // stdout and stderr together
};

Result run(const std::string& args) {
  const std::string cmd = std::string(SPHERE_SIM_EXE) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::string out;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), static_cast<int>(buf.size()), p)) out += buf.data();
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

}  // namespace

TEST_CASE("sphere_sim validate prints the expanded plan of both reference examples", "[sci][validate][app]") {
  for (const char* name : {"example1_waypoints", "example2_formation"}) {
    INFO(name);
    const std::string path = test::config_dir() + "/tests/" + name + ".yaml";
    const Result r = run("validate " + path);
    INFO(r.out);
    REQUIRE(r.exit_code == 0);
    REQUIRE(r.out.find("ok: " + path + " is valid") != std::string::npos);
    REQUIRE(r.out.find("sphere 1 (PADS master)") != std::string::npos);
    REQUIRE(r.out.find("plant: testbed 'iss'") != std::string::npos);
  }
  const Result r = run("validate " + test::config_dir() + "/tests/example1_waypoints.yaml");
  REQUIRE(r.out.find("maneuver 3 'translate to new position'") != std::string::npos);
  // The module's line names its kind and each parameter with its value and unit, however spaced.
  // Maneuver 3 holds with threshold 0.01 m for 2 s.
  bool found = false;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);)
    found = found || (line.find("terminate_hold_pos (terminator)") != std::string::npos &&
                      line.find("threshold=0.01 m") != std::string::npos && line.find("hold_time=2 s") != std::string::npos);
  CHECK(found);
}

TEST_CASE("sphere_sim validate exits 2 with one located error line", "[sci][validate][app]") {
  // An SCI problem ...
  std::string text = test::read_text(test::config_dir() + "/tests/example1_waypoints.yaml");
  const std::string from = "mix_simple: {min_pulse_ms: 15}";
  text.replace(text.find(from), from.size(), "mix_simple: {min_pulse: 15}");
  test::TempFile bad("validate_bad.yaml", text);
  Result r = run("validate " + bad.path());
  INFO(r.out);
  REQUIRE(r.exit_code == 2);
  const std::string loc = bad.path() + ":" + std::to_string(test::line_of(text, "min_pulse: 15")) + ":" +
                          std::to_string(test::column_of(text, "min_pulse: 15"));
  REQUIRE(r.out.rfind("error: " + loc + ": spheres[0].tests[0].maneuvers[0].sequence[3].mix_simple.min_pulse: unknown parameter", 0) == 0);
  // ... and a plant problem in the same file (checked by the plant's loader).
  std::string text2 = test::read_text(test::config_dir() + "/tests/example1_waypoints.yaml");
  const std::string tb = "testbed: iss";
  text2.replace(text2.find(tb), tb.size(), "testbed: mars");
  test::TempFile bad2("validate_bad2.yaml", text2);
  r = run("validate " + bad2.path());
  INFO(r.out);
  REQUIRE(r.exit_code == 2);
  REQUIRE(r.out.find(": testbed: unknown testbed 'mars'") != std::string::npos);
  // ... and a PADS problem (the estimation loader reads `pads:`).
  std::string text3 = test::read_text(test::config_dir() + "/tests/example1_waypoints.yaml");
  text3.replace(text3.find(tb), tb.size(), "testbed: iss\npads: {filtr: mekf}");
  test::TempFile bad3("validate_bad3.yaml", text3);
  r = run("validate " + bad3.path());
  INFO(r.out);
  REQUIRE(r.exit_code == 2);
  REQUIRE(r.out.find(": pads.filtr: unknown key 'filtr'") != std::string::npos);
  // A missing file.
  r = run("validate /nonexistent/table.yaml");
  REQUIRE(r.exit_code == 2);
  REQUIRE(r.out.find("error: /nonexistent/table.yaml: cannot open file") != std::string::npos);
}
