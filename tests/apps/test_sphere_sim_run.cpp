// `sphere_sim run`: exit codes and summary.json keys, as a user sees them.
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "../support/temp_file.hpp"
#include "../support/scratch.hpp"

namespace {

int run(const std::string& args, std::string* out = nullptr) {
  const auto r = spheres::test::run_command(std::string(SPHERE_SIM_EXE) + " " + args);
  if (out) *out = r.out;
  return r.exit_code;
}

std::string data(const std::string& f) { return std::string(SPHERES_TEST_DATA_DIR) + "/" + f; }

}  // namespace

TEST_CASE("run: a completed test exits 0 and writes summary.json with the documented keys", "[apps][run]") {
  const auto dir = ::spheres::test::scratch_root("spheres-run");
  std::string out;
  REQUIRE(run("run " + data("exec_hold.yaml") + " --quiet --out " + dir.string(), &out) == 0);
  INFO(out);
  const auto j = nlohmann::json::parse(std::ifstream(dir / "summary.json"));
  for (const char* k : {"sim_seconds", "wall_seconds", "speedup", "seed", "scheduler"}) REQUIRE(j["run"].contains(k));
  REQUIRE(j["run"]["scheduler"] == "lockstep");
  REQUIRE(j["run"]["seed"] == 4);
  const auto& s = j["spheres"][0];
  for (const char* k : {"id", "tests_completed", "maneuvers_run", "final_position_error_m", "final_attitude_error_deg",
                        "estimation_position_rms_m", "estimation_attitude_rms_deg", "propellant_thruster_seconds",
                        "left_volume", "timing"})
    REQUIRE(s.contains(k));
  REQUIRE(s["tests_completed"] == 1);
  for (const char* task : {"propulsion", "pads", "control", "background"}) REQUIRE(s["timing"].contains(task));
  REQUIRE(std::filesystem::exists(dir / "sphere1_test1_1.csv"));
  // --out names a folder that is new or empty: a second run into it is refused before it flies …
  REQUIRE(run("run " + data("exec_hold.yaml") + " --quiet --seed 77 --out " + dir.string()) == 2);
  REQUIRE(nlohmann::json::parse(std::ifstream(dir / "summary.json"))["run"]["seed"] == 4);
  // … unless --force, which replaces the earlier run's files. --seed overrides the table's seed.
  REQUIRE(run("run " + data("exec_hold.yaml") + " --quiet --force --seed 77 --out " + dir.string()) == 0);
  REQUIRE(nlohmann::json::parse(std::ifstream(dir / "summary.json"))["run"]["seed"] == 77);
  std::filesystem::remove_all(dir);
}

TEST_CASE("run: a test that does not finish exits 1, bad input exits 2 before flying", "[apps][run]") {
  const auto dir = ::spheres::test::scratch_root("spheres-run1");
  REQUIRE(run("run " + data("exec_abort.yaml") + " --quiet --out " + dir.string()) == 1);
  std::string out;
  REQUIRE(run("run /no/such/table.yaml --quiet", &out) == 2);
  const std::string bad_table = spheres::test::read_text(data("exec_hold.yaml"));
  spheres::test::TempFile bad("bad_table.yaml",
                              bad_table.substr(0, bad_table.find("terminate_elapsed")) + "terminate_elapsd: {time: 15.0}\n");
  const auto bad_dir = dir / "bad";
  REQUIRE(run("run " + bad.path() + " --quiet --out " + bad_dir.string(), &out) == 2);
  REQUIRE_THAT(out, Catch::Contains(bad.path() + ":") && Catch::Contains("terminate_elapsd"));
  REQUIRE_FALSE(std::filesystem::exists(bad_dir));  // nothing half-ran: not even the output folder
  std::filesystem::remove_all(dir);
}
