// `sphere_sim campaign` and `sphere_sim merge` as a user runs them: a faults file of example 1,
// two seeds each, in parallel processes; one results table; shards that merge into the same table.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "../support/csv.hpp"
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "../support/temp_file.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kExample1 = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/example1_waypoints.yaml";

struct Scratch {
  explicit Scratch(const std::string& name)
      : path(fs::temp_directory_path() / ("spheres-campaign-" + std::to_string(::getpid()) + "-" + name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path path;
};

spheres::test::CommandResult sim(const std::string& args) {
  return spheres::test::run_command(std::string(SPHERE_SIM_EXE) + " " + args);
}

std::vector<std::vector<std::string>> read_csv(const fs::path& p) { return spheres::test::read_csv(p.string()); }

const char* const kFaults = R"(format: spheres-faults/1
faults:
  - name: nominal
  - name: thruster 3 stuck open
    sphere: 1
    fault: {type: stuck_open, thruster: 3, at: 20.0}
  - name: beacon 2 dead
    sphere: 1
    fault: {type: beacon_dead, beacon: 2, at: 10.0}
)";

}  // namespace

TEST_CASE("a campaign flies every fault for every seed and writes one results table", "[apps][campaign]") {
  Scratch s("all");
  spheres::test::TempFile faults("faults.yaml", kFaults);
  const auto r = sim("campaign " + kExample1 + " --faults " + faults.path() + " --runs 2 --jobs 2 --out " + (s.path / "c").string());
  INFO(r.out);
  REQUIRE(r.exit_code == 0);
  const auto rows = read_csv(s.path / "c" / "results.csv");
  REQUIRE(rows.size() == 7);  // header + 3 faults × 2 seeds
  const std::vector<std::string>& h = rows[0];
  auto col = [&](const std::string& name) {
    const auto it = std::find(h.begin(), h.end(), name);
    REQUIRE(it != h.end());
    return static_cast<std::size_t>(it - h.begin());
  };
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    INFO(row[col("fault")] << " seed " << row[col("seed")]);
    REQUIRE(row.size() == h.size());
    REQUIRE(row[col("seed")] == std::to_string((i - 1) % 2 + 1));
    if (row[col("fault")] == "nominal" || row[col("fault")] == "beacon 2 dead") {
      REQUIRE(row[col("outcome")] == "completed");
      REQUIRE(row[col("fault_detected")] == "false");
    } else {
      REQUIRE(row[col("fault")] == "thruster 3 stuck open");
      REQUIRE(row[col("fault_detected")] == "true");
      REQUIRE(row[col("detected_thruster")] == "3");
      const double t = std::stod(row[col("detection_time_s")]);
      REQUIRE(t > 0.0);
      REQUIRE(t < 1.0);  // detected within a second of the fault
      REQUIRE(row[col("outcome")] != "completed");
    }
  }
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(s.path / "c" / "campaign.json"));
  REQUIRE(j["runs"] == 6);
  REQUIRE(j["faults"][0]["outcomes"]["completed"] == 2);
  REQUIRE(j["faults"][1]["detection"]["detected"] == 2);
  REQUIRE(fs::file_size(s.path / "c" / "campaign.png") > 1000);

  // Two shards, merged, give the same table.
  const std::string base = "campaign " + kExample1 + " --faults " + faults.path() + " --runs 2 --jobs 1 --out ";
  REQUIRE(sim(base + (s.path / "s1").string() + " --shard 1/2").exit_code == 0);
  REQUIRE(sim(base + (s.path / "s2").string() + " --shard 2/2").exit_code == 0);
  REQUIRE(read_csv(s.path / "s1" / "results.csv").size() == 4);  // runs 0, 2, 4 of 6
  REQUIRE(read_csv(s.path / "s2" / "results.csv").size() == 4);
  const auto m = sim("merge " + (s.path / "m").string() + " " + (s.path / "s1").string() + " " + (s.path / "s2").string());
  INFO(m.out);
  REQUIRE(m.exit_code == 0);
  REQUIRE(spheres::test::read_text((s.path / "m" / "results.csv").string()) ==
          spheres::test::read_text((s.path / "c" / "results.csv").string()));
}

TEST_CASE("a campaign refuses a bad faults file, a fault its table cannot take and a bad shard", "[apps][campaign]") {
  Scratch s("bad");
  struct Case {
    std::string faults, args, says;
  };
  const std::vector<Case> cases = {
      {"format: spheres-faults/2\nfaults: [{name: x}]\n", "", "unsupported format"},
      {"format: spheres-faults/1\nfaults: [{name: a}, {name: a}]\n", "", "listed twice"},
      {"format: spheres-faults/1\nfaults: [{name: a, sphere: 2, fault: {type: stuck_open, thruster: 3}}]\n", "", "no sphere 2"},
      {"format: spheres-faults/1\nfaults: [{name: a, sphere: 1, fault: {type: stuck_open, thruster: 13}}]\n", "",
       "does not validate"},
      {"format: spheres-faults/1\nfaults: [{name: a}]\n", " --shard 3/2", "--shard"},
  };
  int n = 0;
  for (const Case& c : cases) {
    spheres::test::TempFile faults("bad_faults.yaml", c.faults);
    const auto r = sim("campaign " + kExample1 + " --faults " + faults.path() + " --runs 1 --out " +
                       (s.path / std::to_string(++n)).string() + c.args);
    INFO(c.faults << c.args << "\n" << r.out);
    REQUIRE(r.exit_code == 2);
    REQUIRE_THAT(r.out, Catch::Contains("error: ") && Catch::Contains(c.says));
  }
}
