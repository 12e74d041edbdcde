// End-to-end: the sphere_sim binary, as a user runs it.
#include <array>
#include <cstdio>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "../support/temp_file.hpp"

namespace {

using Result = spheres::test::CommandResult;

Result run(const std::string& args) { return spheres::test::run_command(std::string(SPHERE_SIM_EXE) + " " + args); }

nlohmann::json run_json(const std::string& args) {
  const Result r = run(args);
  INFO(r.out);
  REQUIRE(r.exit_code == 0);
  return nlohmann::json::parse(r.out);
}

}  // namespace

TEST_CASE("inspect vehicle flight --thrust 0.15 --json: z-torque 0.0291 N·m from 3 and 10", "[apps]") {
  const auto j = run_json("inspect vehicle flight --thrust 0.15 --json");
  REQUIRE(j["geometry"] == "flight");
  REQUIRE(j["thrust_n"].get<double>() == 0.15);
  REQUIRE(j["max_torque_nm"][2].get<double>() == Approx(0.0291));
  REQUIRE(j["torque_thrusters"][2] == nlohmann::json::array({3, 10}));
  REQUIRE(j["max_force_n"][0].get<double>() == Approx(0.30));
  REQUIRE(j["pair_effectiveness"].size() == 6);
  const std::vector<double> row4{0, 0, 0, 0, 1, -1};  // Eq. 2.23, row m_x/r
  for (std::size_t c = 0; c < 6; ++c) REQUIRE(j["pair_effectiveness"][3][c].get<double>() == Approx(row4[c]).margin(1e-12));
  REQUIRE(j["mixing_matrix"][0][0].get<double>() == Approx(0.5));                       // Eq. 2.24
  REQUIRE(j["effectiveness"].size() == 6);
  REQUIRE(j["effectiveness"][0].size() == 12);
  REQUIRE(j["effectiveness"][0][0].get<double>() == Approx(0.15));  // thruster 1 pushes +x with φ
}

TEST_CASE("inspect vehicle prototype --thrust 0.15 --json: 0.048 N·m from six thrusters", "[apps]") {
  const auto j = run_json("inspect vehicle prototype --thrust 0.15 --json");
  REQUIRE(j["geometry"] == "prototype");
  REQUIRE(j["max_torque_nm"][2].get<double>() == Approx(0.048));
  REQUIRE(j["torque_thrusters"][2] == nlohmann::json::array({2, 4, 5, 8, 10, 11}));  // Table 2.2, +z
  REQUIRE(j["mixing_matrix"][0][3].get<double>() == Approx(-0.25));                    // Eq. 2.14
}

TEST_CASE("inspect vehicle prints readable tables", "[apps]") {
  const Result r = run("inspect vehicle flight");
  REQUIRE(r.exit_code == 0);
  REQUIRE_THAT(r.out, Catch::Contains("Mixing matrix M") && Catch::Contains("Pair effectiveness M^-1") &&
                          Catch::Contains("Pure body-axis authority") && Catch::Contains("Effectiveness (6x12)"));
}

TEST_CASE("bad input exits 2 with a one-line message", "[apps]") {
  SECTION("unknown vehicle name") {
    const Result r = run("inspect vehicle flihgt");
    REQUIRE(r.exit_code == 2);
    REQUIRE_THAT(r.out, Catch::StartsWith("error: ") && Catch::Contains("unknown vehicle 'flihgt'"));
  }
  SECTION("negative thrust") {
    const Result r = run("inspect vehicle flight --thrust -0.1");
    REQUIRE(r.exit_code == 2);
    REQUIRE_THAT(r.out, Catch::Contains("--thrust"));
  }
  SECTION("malformed vehicle file: file, line, column and key") {
    spheres::test::TempFile f("broken.yaml", "format: spheres-vehicle/1\nname: x\ngeometry: flight\nmass: [1, 2]\n");
    const Result r = run("inspect vehicle " + f.path());
    REQUIRE(r.exit_code == 2);
    REQUIRE(r.out == "error: " + f.path() + ":4:7: mass: expected a number, got a list\n");
  }
  SECTION("unknown option and missing argument") {
    REQUIRE(run("inspect vehicle flight --thrus 1").exit_code == 2);
    REQUIRE(run("inspect vehicle").exit_code == 2);
    REQUIRE(run("").exit_code == 2);
  }
}

TEST_CASE("bench plant --json: the spans it flies (quiet, busy, coasted) give what stepping every ms gives", "[apps][bench]") {
  // The sinks' checksum of every IMU sample and ToF frame, and the spheres' final poses, bit for
  // bit (JSON numbers round-trip doubles).
  const auto spans = run_json("bench plant --spheres 3 --seconds 3 --json");
  const auto every = run_json("bench plant --spheres 3 --seconds 3 --json --every-ms");
  CHECK(spans["quiet_ms"].get<std::int64_t>() > 1000);
  CHECK(spans["busy_ms"].get<std::int64_t>() > 300);
  CHECK(spans["busy_coasted_ms"].get<std::int64_t>() > 100);
  CHECK(every["quiet_ms"].get<std::int64_t>() == 0);
  CHECK(every["busy_ms"].get<std::int64_t>() == 0);
  CHECK(spans["imu_samples"] == every["imu_samples"]);
  CHECK(spans["tof_frames"] == every["tof_frames"]);
  CHECK(spans["receptions"] == every["receptions"]);
  CHECK(spans["checksum"].get<double>() == every["checksum"].get<double>());
}
