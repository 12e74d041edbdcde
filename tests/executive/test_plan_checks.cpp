// Values that are each in range but cannot be flown in this room, with this vehicle and control
// period (spheres/sci/plan_checks.hpp), and ground scripts that could never complete: refused with
// the module's table location before anything flies. The tables are the examples, edited through
// yaml-cpp.
#include <string>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "../support/config_error.hpp"
#include "scenario_support.hpp"
#include "spheres/executive/flight_software.hpp"
#include "spheres/sci/plan_checks.hpp"

using namespace spheres;

namespace {

// The example's document; `edit` changes it; the result parsed as if it were the example's file.
template <typename Edit>
config::Node edited(const std::string& example, Edit edit) {
  const std::string path = test::config_table(example);
  YAML::Node doc = YAML::LoadFile(path);
  edit(doc);
  YAML::Emitter out;
  out << doc;
  return config::Node::load_string(out.c_str(), path);
}

// The maneuver list of sphere index `s`'s first test (inside its repeat block if it has one, as
// example 2's).
YAML::Node maneuvers(YAML::Node& doc, std::size_t s) {
  YAML::Node list = doc["spheres"][s]["tests"][0]["maneuvers"];
  return list[0]["repeat"] ? list[0]["maneuvers"] : list;
}

// The parameters of module `name` at sequence position `k` of maneuver `m` of that list.
YAML::Node module_params(YAML::Node& doc, std::size_t s, std::size_t m, std::size_t k, const std::string& name) {
  YAML::Node entry = maneuvers(doc, s)[m]["sequence"][k];
  REQUIRE(entry[name].IsDefined());
  return entry[name];
}

// The first error FlightSoftware reports for the edited table.
template <typename Edit>
config::ConfigError flight_error(const std::string& example, Edit edit) {
  const config::Node root = edited(example, edit);
  return test::expect_config_error([&] { exec::FlightSoftware fs(root); });
}

template <typename Edit>
void flies(const std::string& example, Edit edit) {
  const config::Node root = edited(example, edit);
  REQUIRE_NOTHROW(exec::FlightSoftware(root));
}

}  // namespace

TEST_CASE("the examples pass the plan checks", "[executive][plan_checks]") {
  for (const char* t : {"example1_waypoints.yaml", "example1_waypoints_lab.yaml", "example2_formation.yaml",
                        "example2_formation_lab.yaml", "example3_triangle.yaml"}) {
    INFO(t);
    const config::Node root = config::Node::load_file(test::config_table(t));
    const exec::FlightSoftware fs(root);
    REQUIRE_NOTHROW(sci::check_ground_script(fs.plan(), 1e6));
  }
}

TEST_CASE("a target the sphere's shell cannot reach is refused, one that fits is flown", "[executive][plan_checks]") {
  // The ISS volume is [0, 2] m on each axis and the flight vehicle's shell radius 0.105 m: a
  // centre may go from 0.105 to 1.895 m.
  const auto e = flight_error("example1_waypoints.yaml", [](YAML::Node& d) {
    module_params(d, 0, 2, 0, "regulate_specified")["position"] = std::vector<double>{1.1, 0.8, 30.0};
  });
  REQUIRE(e.where().line > 0);
  REQUIRE_THAT(e.message(), Catch::Contains("regulate_specified") && Catch::Contains("z = 30") &&
                                Catch::Contains("outside the test volume"));
  const auto near_wall = flight_error("example1_waypoints.yaml", [](YAML::Node& d) {
    module_params(d, 0, 2, 0, "regulate_specified")["position"] = std::vector<double>{1.95, 1.0, 1.0};
  });
  REQUIRE_THAT(near_wall.message(), Catch::Contains("x = 1.95"));
  flies("example1_waypoints.yaml", [](YAML::Node& d) {
    module_params(d, 0, 2, 0, "regulate_specified")["position"] = std::vector<double>{1.89, 0.11, 1.0};
  });
}

TEST_CASE("an init position the sphere's shell cannot be at is refused, with its location", "[executive][plan_checks]") {
  // init.position is the estimate a test starts from (init_position): ISS volume [0, 2] m, shell
  // radius 0.105 m, so 0.105..1.895 m on each axis.
  const auto e = flight_error("example1_waypoints.yaml", [](YAML::Node& d) {
    d["spheres"][0]["init"]["position"] = std::vector<double>{1.0, 2.5, 1.0};
  });
  REQUIRE(e.where().line > 0);
  REQUIRE(e.key_path() == "spheres[0].init.position");
  REQUIRE_THAT(e.message(), Catch::Contains("y = 2.5 m") && Catch::Contains("outside the test volume") &&
                                Catch::Contains("0.105..1.895 m"));
  const auto near_wall = flight_error("example1_waypoints.yaml", [](YAML::Node& d) {
    d["spheres"][0]["init"]["position"] = std::vector<double>{1.0, 1.0, 0.1};
  });
  REQUIRE_THAT(near_wall.message(), Catch::Contains("z = 0.1 m"));
  flies("example1_waypoints.yaml", [](YAML::Node& d) {
    d["spheres"][0]["init"]["position"] = std::vector<double>{0.106, 1.894, 1.0};
  });
  // On the lab table z is not flown: any z passes, x and y are checked.
  flies("example1_waypoints_lab.yaml", [](YAML::Node& d) {
    YAML::Node p = d["spheres"][0]["init"]["position"];
    REQUIRE(p.IsDefined());
    p[2] = 40.0;
  });
}

TEST_CASE("a circle wider than the room is refused, for the leader and the follower", "[executive][plan_checks]") {
  // Example 2: circles of radius 0.5 m about (1, 1, 1). Radius 0.9 m reaches x = 1.9 m, past the
  // 1.895 m a centre may reach; 0.85 m fits.
  const auto leader = flight_error("example2_formation.yaml", [](YAML::Node& d) {
    module_params(d, 0, 1, 1, "circle_z")["radius"] = 0.9;
  });
  REQUIRE_THAT(leader.message(), Catch::Contains("circle_z") && Catch::Contains("outside the test volume"));
  const auto follower = flight_error("example2_formation.yaml", [](YAML::Node& d) {
    YAML::Node seq = maneuvers(d, 1);
    for (std::size_t m = 0; m < seq.size(); ++m)
      for (std::size_t k = 0; k < seq[m]["sequence"].size(); ++k)
        if (seq[m]["sequence"][k]["circle_z_lag"]) seq[m]["sequence"][k]["circle_z_lag"]["radius"] = 0.95;
  });
  REQUIRE_THAT(follower.message(), Catch::Contains("circle_z_lag") && Catch::Contains("outside the test volume"));
  flies("example2_formation.yaml", [](YAML::Node& d) { module_params(d, 0, 1, 1, "circle_z")["radius"] = 0.85; });
  const auto polar = flight_error("example2_formation.yaml", [](YAML::Node& d) {
    module_params(d, 0, 0, 1, "regulate_polar")["radius"] = 1.5;
  });
  REQUIRE_THAT(polar.message(), Catch::Contains("regulate_polar") && Catch::Contains("x = 2.5"));
}

TEST_CASE("periods shorter than the control period are refused", "[executive][plan_checks]") {
  // 10 Hz control: 0.1 s per step.
  const auto circle = flight_error("example2_formation.yaml", [](YAML::Node& d) {
    module_params(d, 0, 1, 1, "circle_z")["period"] = 0.15;
  });
  REQUIRE_THAT(circle.message(), Catch::Contains("period 0.15") && Catch::Contains("two control periods"));
  flies("example2_formation.yaml", [](YAML::Node& d) { module_params(d, 0, 1, 1, "circle_z")["period"] = 0.2; });
  const auto telemetry = flight_error("example2_formation.yaml", [](YAML::Node& d) {
    module_params(d, 0, 1, 0, "telemetry")["period"] = 0.05;
  });
  REQUIRE_THAT(telemetry.message(), Catch::Contains("telemetry") && Catch::Contains("shorter than the control period"));
  flies("example2_formation.yaml", [](YAML::Node& d) { module_params(d, 0, 1, 0, "telemetry")["period"] = 0.5; });
  const auto pulse = flight_error("example1_waypoints.yaml", [](YAML::Node& d) {
    module_params(d, 0, 0, 3, "mix_simple")["min_pulse_ms"] = 150;
  });
  REQUIRE_THAT(pulse.message(), Catch::Contains("min_pulse_ms 150") && Catch::Contains("100 ms"));
  flies("example1_waypoints.yaml", [](YAML::Node& d) { module_params(d, 0, 0, 3, "mix_simple")["min_pulse_ms"] = 100; });
  // At 2 Hz the same 150 ms fits.
  flies("example1_waypoints.yaml", [](YAML::Node& d) {
    d["spheres"][0]["init"]["control_frequency"] = 2;
    module_params(d, 0, 0, 3, "mix_simple")["min_pulse_ms"] = 150;
  });
}

TEST_CASE("a follower whose leader never sends it its state is refused", "[executive][plan_checks]") {
  // Example 2's leader shares its state (telemetry to: [2]) in both maneuvers; without that the
  // follower's circle_z_lag holds its own angle for ever.
  const auto e = flight_error("example2_formation.yaml", [](YAML::Node& d) {
    YAML::Node list = maneuvers(d, 0);
    for (std::size_t m = 0; m < list.size(); ++m) {
      YAML::Node kept(YAML::NodeType::Sequence);
      for (const auto& entry : list[m]["sequence"])
        if (!entry["telemetry"]) kept.push_back(entry);
      list[m]["sequence"] = kept;
    }
  });
  REQUIRE_THAT(e.message(), Catch::Contains("circle_z_lag") && Catch::Contains("leader sphere 1 never sends its state to sphere 2"));
}

TEST_CASE("a ground script that could never fly a test is refused", "[executive][plan_checks]") {
  auto script_error = [](auto edit, double limit = 300.0) {
    const config::Node root = edited("example1_waypoints.yaml", edit);
    const exec::FlightSoftware fs(root);
    return test::expect_config_error([&] { sci::check_ground_script(fs.plan(), limit); });
  };
  const auto empty = script_error([](YAML::Node& d) { d["ground"] = YAML::Node(YAML::NodeType::Sequence); });
  REQUIRE_THAT(empty.message(), Catch::Contains("begins no test"));
  REQUIRE(empty.where().line > 0);
  const auto unpowered = script_error([](YAML::Node& d) {
    YAML::Node g(YAML::NodeType::Sequence);
    g.push_back(d["ground"][1]);  // enable
    g.push_back(d["ground"][2]);  // begin_test
    d["ground"] = g;
  });
  REQUIRE_THAT(unpowered.message(), Catch::Contains("while the spheres are off"));
  const auto powered_off = script_error([](YAML::Node& d) {
    YAML::Node off;
    off["at"] = 3.0;
    off["cmd"] = "power_off";
    YAML::Node g(YAML::NodeType::Sequence);
    for (std::size_t i = 0; i < d["ground"].size(); ++i) {
      if (i == 2) g.push_back(off);
      g.push_back(d["ground"][i]);
    }
    d["ground"] = g;
  });
  REQUIRE_THAT(powered_off.message(), Catch::Contains("while the spheres are off"));
  // begin_test at 5 s: a 5 s limit never reaches it, a 5.1 s one does.
  const auto late = script_error([](YAML::Node&) {}, 5.0);
  REQUIRE_THAT(late.message(), Catch::Contains("begin_test at 5 s is not before simulation.duration_limit (5 s)"));
  const config::Node root = config::Node::load_file(test::config_table("example1_waypoints.yaml"));
  REQUIRE_NOTHROW(sci::check_ground_script(exec::FlightSoftware(root).plan(), 5.1));
}
