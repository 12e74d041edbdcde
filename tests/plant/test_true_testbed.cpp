// simulation.true_testbed: the plant flies the layout as it is while the flight software
// keeps the table's nominal one; only the same room is accepted.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "spheres/config/paths.hpp"
#include "spheres/plant/plant.hpp"
#include "spheres/plant/scenario.hpp"

using namespace spheres;
using namespace spheres::plant;

namespace {

std::string table(const std::string& true_testbed) {
  return "format: spheres/1\nname: t\ntestbed: iss\nvehicle: flight\nplugins: []\n"
         "simulation: {seed: 1, true_testbed: " + true_testbed + "}\nground: []\n"
         "spheres:\n  - id: 1\n    true_initial_state: {position: [1.0, 1.0, 1.0]}\n";
}

}  // namespace

TEST_CASE("true_testbed: the plant's beacons, latencies and air are the true file's", "[plant][true_testbed]") {
  const PlantScenario sc = parse_plant_scenario(config::Node::load_string(table("iss_misplaced"), "t.yaml"));
  const Testbed truth = load_testbed(config::resolve("testbeds", "iss_misplaced"));
  const Testbed nominal = load_testbed(config::resolve("testbeds", "iss"));
  REQUIRE(sc.testbed.name == "iss_misplaced");
  REQUIRE(sc.nominal_testbed_source == nominal.source);
  for (std::size_t j = 0; j < 5; ++j) {
    REQUIRE((sc.testbed.beacons[j].position - truth.beacons[j].position).norm() == 0.0);
    REQUIRE(sc.testbed.beacons[j].timing_offset == truth.beacons[j].timing_offset);
    const double off = (truth.beacons[j].position - nominal.beacons[j].position).norm();
    REQUIRE(off > 0.010);  // the shipped file: every beacon 1–3 cm off its nominal spot
    REQUIRE(off < 0.030);
  }
  REQUIRE(sc.testbed.speed_of_sound() > nominal.speed_of_sound());

  // The plant measures it: a beacon's time of flight holds the path over the true c plus its latency.
  Plant plant(sc);
  struct Frames : hal::HardwareListener {
    hal::TofFrame last;
    int n = 0;
    void on_imu(const hal::ImuSample&) override {}
    void on_ir(const hal::IrEvent&) override {}
    void on_tof(const hal::TofFrame& f) override { last = f, ++n; }
    void on_radio(const hal::RadioPacket&) override {}
  } frames;
  plant.hardware(1).set_listener(&frames);
  plant.hardware(1).request_ir_flash();
  plant.run_until(0.2);
  REQUIRE(frames.n == 1);
  int checked = 0;
  for (int j = 0; j < 5; ++j)
    for (int f = 0; f < 6; ++f)
      for (int r = 0; r < 4; ++r) {
        if (!frames.last.is_valid(j, f, r)) continue;
        const double centre = (truth.beacons[static_cast<std::size_t>(j)].position - Vec3(1.0, 1.0, 1.0)).norm();
        const double tof = frames.last.tof[j][f][r] - truth.beacons[static_cast<std::size_t>(j)].timing_offset;
        // receivers sit 0.1 m from the centre; bias ≤ 2 cm, echoes aside
        if (tof * sc.testbed.speed_of_sound() < centre + 0.2) REQUIRE(std::fabs(tof * sc.testbed.speed_of_sound() - centre) < 0.15);
        ++checked;
      }
  REQUIRE(checked > 10);
}

TEST_CASE("true_testbed must be the same room: another volume or gravity is refused at the key", "[plant][true_testbed]") {
  REQUIRE_THROWS_WITH(parse_plant_scenario(config::Node::load_string(table("lab"), "t.yaml")),
                      Catch::Contains("t.yaml:") && Catch::Contains("simulation.true_testbed") &&
                          Catch::Contains("gravity differs"));
  REQUIRE_THROWS_WITH(parse_plant_scenario(config::Node::load_string(table("no_such_testbed"), "t.yaml")),
                      Catch::Contains("simulation.true_testbed"));
}
