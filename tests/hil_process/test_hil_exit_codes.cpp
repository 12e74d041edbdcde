// The HIL programs keep sphere_sim's exit-code contract: 0 completed, 1 a test did not finish,
// 2 bad input or a bad environment — one escaped `error:` line, nothing started. Here: a table no
// room can fly, and a missing sphere_plant.
#include <unistd.h>

#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "process.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres::test;

namespace {

const std::string kConfig = SPHERES_SOURCE_CONFIG_DIR;
const std::string kPlant = SPHERE_PLANT_EXE;
const std::string kExec = SPHERE_EXEC_EXE;
const std::string kCtl = SPHERE_CTL_EXE;
const std::string kHil = SPHERE_HIL_EXE;
constexpr auto kTimeout = std::chrono::milliseconds(60000);

std::string scratch(const std::string& name) { return ::spheres::test::scratch_dir("spheres_hil_exit", name); }

std::vector<std::string> lines_starting(const std::string& text, const std::string& prefix) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (at < text.size()) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    if (text.compare(at, prefix.size(), prefix) == 0) out.push_back(text.substr(at, end - at));
    at = end + 1;
  }
  return out;
}

// Runs argv to its end in `dir` (its output as N.out / N.err, N counting up); returns the exit
// status and what it wrote to stderr.
std::pair<int, std::string> run_in(const std::string& dir, int& n, const std::vector<std::string>& argv) {
  const std::string base = dir + "/" + std::to_string(++n);
  const int rc = run(argv, base + ".out", base + ".err", kTimeout);
  return {rc, read_file(base + ".err")};
}

// example 1 edited by `edit`, written to dir/name.
template <typename Edit>
std::string edited_example1(const std::string& dir, const std::string& name, Edit edit) {
  YAML::Node doc = YAML::LoadFile(kConfig + "/tests/example1_waypoints.yaml");
  edit(doc);
  YAML::Emitter e;
  e << doc;
  const std::string path = dir + "/" + name;
  std::ofstream(path) << e.c_str();
  return path;
}

}  // namespace

TEST_CASE("a table whose target lies outside the volume is refused by every HIL program with exit 2",
          "[hil][process][exit_codes]") {
  const std::string dir = scratch("outside");
  const std::string table = edited_example1(dir, "outside.yaml", [](YAML::Node& doc) {
    doc["spheres"][0]["tests"][0]["maneuvers"][2]["sequence"][0]["regulate_specified"]["position"] =
        std::vector<double>{1.1, 0.8, 30.0};
  });
  const std::vector<std::vector<std::string>> programs = {{kPlant, table, "--out", dir + "/plant_out"},
                                                          {kExec, table, "--sphere", "1"},
                                                          {kCtl, "--script", table},
                                                          {kHil, "run", table, "--out", dir + "/hil_out"}};
  int n = 0;
  for (const auto& argv : programs) {
    INFO(argv[0]);
    const auto [rc, said] = run_in(dir, n, argv);
    INFO(said);
    CHECK(rc == 2);
    const auto errors = lines_starting(said, "error: ");
    REQUIRE(errors.size() == 1);
    CHECK_THAT(errors[0], Catch::StartsWith("error: " + table + ":") && Catch::Contains("outside the test volume"));
    CHECK(started_pids(said).empty());  // sphere_hil started nobody
  }
  CHECK(!fs::exists(dir + "/hil_out/summary.json"));
}

TEST_CASE("with no sphere_plant, sphere_exec and sphere_ctl say so in one error line and exit 2",
          "[hil][process][exit_codes]") {
  // UDP on the loopback interface: nothing in /dev/shm, nothing leaves the host.
  const std::string dir = scratch("no_plant");
  const std::string table = kConfig + "/tests/example1_waypoints.yaml";
  const std::vector<std::string> wires = {"--domain", "131", "--transport", "udp", "--wait-peers", "0.5"};
  struct Case {
    std::vector<std::string> argv;
    std::string prefix;
  };
  const std::vector<Case> cases = {{{kExec, table, "--sphere", "1"}, "error: sphere_exec 1: no sphere_plant"},
                                   {{kCtl, "--script", table}, "error: sphere_ctl: no sphere_plant"}};
  int n = 0;
  for (const Case& c : cases) {
    std::vector<std::string> argv = c.argv;
    argv.insert(argv.end(), wires.begin(), wires.end());
    INFO(argv[0]);
    const auto [rc, said] = run_in(dir, n, argv);
    INFO(said);
    CHECK(rc == 2);
    CHECK(lines_starting(said, "error: ").size() == 1);
    CHECK(lines_starting(said, c.prefix).size() == 1);
  }
}

TEST_CASE("sphere_ctl and sphere_hil refuse a ground script that begins no test", "[hil][process][exit_codes]") {
  const std::string dir = scratch("no_test");
  const std::string table =
      edited_example1(dir, "no_test.yaml", [](YAML::Node& doc) { doc["ground"] = YAML::Node(YAML::NodeType::Sequence); });
  int n = 0;
  for (const auto& argv : std::vector<std::vector<std::string>>{{kCtl, "--script", table, "--wait-peers", "0.5"},
                                                                {kHil, "run", table, "--out", dir + "/out"}}) {
    INFO(argv[0]);
    const auto [rc, said] = run_in(dir, n, argv);
    INFO(said);
    CHECK(rc == 2);
    CHECK(lines_starting(said, "error: " + table + ":").size() == 1);
    CHECK_THAT(said, Catch::Contains("begins no test"));
    CHECK(started_pids(said).empty());
  }
}
