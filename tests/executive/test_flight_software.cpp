// The flight side of a table, assembled without the plant (flight_software.hpp): what sphere_sim
// and sphere_exec both build their vehicles from.
#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "../support/temp_file.hpp"
#include "scenario_support.hpp"
#include "spheres/executive/flight_software.hpp"

using namespace spheres;

TEST_CASE("the flight side of example 3: setups from the table's init, never from the truth", "[executive][flight]") {
  const config::Node root = config::Node::load_file(test::config_table("example3_triangle.yaml"));
  const exec::FlightSoftware fs(root);
  REQUIRE(fs.sphere_ids() == std::vector<int>{1, 2, 3});
  REQUIRE(fs.plan().participants() == 0b1110);
  for (int id : fs.sphere_ids()) {
    const exec::VehicleSetup s = fs.setup(id);
    INFO("sphere " << id);
    REQUIRE(s.id == id);
    REQUIRE(s.pads_master == (id == 1));          // pads_master: true on sphere 1
    REQUIRE(s.control_frequency == 10);
    REQUIRE(s.global_period == Approx(1.0));      // default pads.global_rate 1 Hz
    REQUIRE(s.participants == 0b1110);
    // example 3 gives no init position: the estimate starts at the volume's centre (1, 1, 1),
    // not at the true initial state (1.38, 1.02, 1.0) the plant reads.
    REQUIRE((s.initial_estimate.position - Vec3(1.0, 1.0, 1.0)).norm() < 1e-12);
    REQUIRE(s.model == &fs.vehicle(id));
    REQUIRE(s.model->mass == Approx(3.6));
    REQUIRE(s.testbed == &fs.testbed());
    REQUIRE(fs.tests_expected(id) == 1);
    REQUIRE(fs.make_program(id)->maneuver_count(1) == 3);
  }
  REQUIRE(fs.testbed().name == "iss");
  REQUIRE_THROWS_AS(fs.setup(4), std::out_of_range);
}

TEST_CASE("the flight side honours init, the PADS section and a per-sphere vehicle", "[executive][flight]") {
  YAML::Node doc = YAML::LoadFile(test::data_table("exec_hold.yaml"));
  doc["pads"]["global_rate"] = 4;
  REQUIRE(doc["spheres"][0].remove("pads_master"));  // the only sphere: the master by default
  doc["spheres"][0]["vehicle"] = "prototype";
  YAML::Emitter e;
  e << doc;
  const test::TempFile table("flight_side.yaml", e.c_str());
  const exec::FlightSoftware fs(config::Node::load_file(table.path()));
  const exec::VehicleSetup s = fs.setup(1);
  REQUIRE(s.pads_master);                          // the only sphere flashes (4.3.10 rule 3)
  REQUIRE(s.global_period == Approx(0.25));
  REQUIRE((s.initial_estimate.position - Vec3(1.0, 1.0, 1.0)).norm() < 1e-12);  // init, not the truth (0.98, 1.02, 1)
  REQUIRE(s.model->name == "prototype");
  REQUIRE(fs.pads().global_rate == 4.0);
}
