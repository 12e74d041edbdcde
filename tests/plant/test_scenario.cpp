// Bad scenario input is a clear error naming the key; nothing runs.
#include <string>

#include <catch2/catch.hpp>

#include "../support/temp_file.hpp"
#include "plant_fixtures.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/plant/scenario.hpp"

using namespace spheres;

namespace {

const char* kGood =
    "format: spheres/1\n"
    "name: s\n"
    "testbed: iss\n"
    "vehicle: flight\n"
    "simulation: {seed: 5, gravity: zero}\n"
    "spheres:\n"
    "  - id: 1\n"
    "    true_initial_state: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}\n"
    "    faults: [{thruster: 4, type: weak, factor: 0.5, at: 2.0}]\n"
    "  - id: 2\n"
    "    true_initial_state: {position: [1.5, 1.0, 1.0]}\n";

config::ConfigError load_error(const std::string& text, const std::string& name = "bad.yaml") {
  test::TempFile f(name, text);
  try {
    plant::load_plant_scenario(f.path());
  } catch (const config::ConfigError& e) {
    return e;
  }
  FAIL("expected a ConfigError for:\n" << text);
  throw std::logic_error("unreachable");
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  REQUIRE(p != std::string::npos);
  return s.replace(p, from.size(), to);
}

}  // namespace

TEST_CASE("a good scenario loads with its faults", "[plant][scenario]") {
  test::TempFile f("good.yaml", kGood);
  const auto sc = plant::load_plant_scenario(f.path());
  REQUIRE(sc.seed == 5);
  REQUIRE(sc.spheres.size() == 2);
  REQUIRE(sc.spheres[0].faults.size() == 1);
  REQUIRE(sc.spheres[0].faults[0].type == plant::FaultType::Weak);
  REQUIRE(sc.spheres[0].faults[0].factor == 0.5);
  REQUIRE(sc.testbed.name == "iss");
  REQUIRE(sc.sts.bandwidth > 0.0);
}

TEST_CASE("bad scenarios name the key", "[plant][scenario]") {
  struct Case {
    const char* what;
    std::string from, to, key, message;
  };
  const std::vector<Case> cases = {
      {"sphere in a wall", "[1.5, 1.0, 1.0]", "[1.95, 1.0, 1.0]", "spheres[1].true_initial_state.position", "inside a wall"},
      {"sphere in another", "[1.5, 1.0, 1.0]", "[1.1, 1.0, 1.0]", "spheres[1].true_initial_state.position", "inside sphere 1"},
      {"unknown fault type", "type: weak", "type: leaky", "spheres[0].faults[0].type", "not one of"},
      {"negative fault time", "at: 2.0", "at: -1.0", "spheres[0].faults[0].at", "out of range"},
      {"factor out of range", "factor: 0.5", "factor: 1.5", "spheres[0].faults[0].factor", "out of range"},
      {"thruster 13", "thruster: 4", "thruster: 13", "spheres[0].faults[0].thruster", "out of range"},
      {"unknown testbed", "testbed: iss", "testbed: mars", "testbed", "unknown testbed 'mars'"},
      {"gravity mismatch", "gravity: zero", "gravity: lab", "simulation.gravity", "does not match"},
      {"non-unit quaternion", "quaternion: [0, 0, 0, 1]", "quaternion: [0, 0, 0.5, 1]",
       "spheres[0].true_initial_state.quaternion", "unit length"},
      {"duplicate sphere", "  - id: 2", "  - id: 1", "spheres[1].id", "listed twice"},
      {"typo in a sphere", "    faults:", "    fault:", "spheres[0].fault", "did you mean faults"},
      {"negative seed", "seed: 5", "seed: -5", "simulation.seed", "out of range"},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    const auto e = load_error(replace(kGood, c.from, c.to));
    INFO(e.what());
    REQUIRE(e.key_path() == c.key);
    REQUIRE_THAT(e.message(), Catch::Contains(c.message));
    REQUIRE(e.where().line > 0);
  }
}

TEST_CASE("bad testbeds: a beacon outside the volume, a negative rate", "[plant][scenario]") {
  const std::string iss = test::read_text(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/testbeds/iss.yaml");
  {
    test::TempFile tb("bad_testbed.yaml", replace(iss, "position: [1.00, 2.00, 1.90]", "position: [1.00, 2.50, 1.90]"));
    const auto e = load_error(replace(kGood, "testbed: iss", "testbed: " + tb.path()));
    REQUIRE(e.where().file == tb.path());
    REQUIRE(e.key_path() == "beacons[2].position");
    REQUIRE_THAT(e.message(), Catch::Contains("outside the test volume"));
  }
  {
    test::TempFile tb("bad_testbed.yaml", replace(iss, "sts: {latency: 0.002, bandwidth: 7200.0", "sts: {latency: 0.002, bandwidth: -7200.0"));
    const auto e = load_error(replace(kGood, "testbed: iss", "testbed: " + tb.path()));
    REQUIRE(e.key_path() == "radio.sts.bandwidth");
    REQUIRE_THAT(e.message(), Catch::Contains("out of range"));
  }
  {
    const std::string flight = test::read_text(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/flight.yaml");
    test::TempFile v("bad_vehicle.yaml", replace(flight, "imu_sample_rate: 100.0", "imu_sample_rate: -50.0"));
    const auto e = load_error(replace(kGood, "vehicle: flight", "vehicle: " + v.path()));
    REQUIRE(e.key_path() == "hardware_model.imu_sample_rate");
  }
}

TEST_CASE("lab scenarios must sit on the table", "[plant][scenario]") {
  std::string lab = replace(kGood, "testbed: iss", "testbed: lab");
  lab = replace(lab, "gravity: zero", "gravity: lab");
  lab = replace(lab, "[1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]", "[0.5, 0.5, 0.3], quaternion: [0, 0, 0, 1]");
  lab = replace(lab, "[1.5, 1.0, 1.0]", "[0.8, 0.5, 0.3]");
  test::TempFile f("lab.yaml", lab);
  REQUIRE(plant::load_plant_scenario(f.path()).testbed.gravity == GravityMode::Lab);
  auto e = load_error(replace(lab, "[0.8, 0.5, 0.3]", "[0.8, 0.5, 0.5]"));
  REQUIRE_THAT(e.message(), Catch::Contains("z = 0.3"));
  e = load_error(replace(lab, "quaternion: [0, 0, 0, 1]", "quaternion: [0.6, 0, 0, 0.8]"));
  REQUIRE_THAT(e.message(), Catch::Contains("rotation about z"));
}
