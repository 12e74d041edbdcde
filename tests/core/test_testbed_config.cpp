// Testbed files as core (flight code) reads them: the geometry; the plant-only sections —
// `ultrasound:` (ranging errors) and `radio:` (channels) — are known keys core does not read
// (the plant's: tests/plant/test_hardware_model.cpp, test_scenario.cpp).
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "../support/config_error.hpp"
#include "../support/temp_file.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/model/testbed.hpp"

using namespace spheres;

namespace {

const std::string kIss = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/testbeds/iss.yaml";

// iss.yaml without its ultrasound and radio sections (the geometry only).
std::string geometry_only() {
  const std::string good = test::read_text(kIss);
  const auto from = good.find("# Ultrasound error model");
  REQUIRE(from != std::string::npos);
  return good.substr(0, from);
}

}  // namespace

TEST_CASE("core reads a testbed's geometry and skips the plant's ultrasound and radio sections", "[config][testbed]") {
  const Testbed tb = load_testbed(kIss);
  REQUIRE(tb.name == "iss");
  REQUIRE(tb.source == kIss);
  REQUIRE(tb.beacons.size() == 5);
  REQUIRE(tb.speed_of_sound() == Approx(331.3 * std::sqrt(1.0 + 22.0 / 273.15)));

  const std::string geometry = geometry_only();
  {
    test::TempFile file("geometry.yaml", geometry);
    const Testbed g = load_testbed(file.path());
    REQUIRE(g.beacons.size() == 5);
    REQUIRE((g.volume_max - tb.volume_max).norm() == 0.0);
  }
  {  // not read here, so not checked here either
    test::TempFile file("odd.yaml", geometry + "ultrasound: {not: read}\nradio: [nor, this]\n");
    REQUIRE(load_testbed(file.path()).name == "iss");
  }
  {  // anything else is still an unknown key, and a caller may name keys of its own
    test::TempFile file("extra.yaml", geometry + "lighting: dim\n");
    const auto e = spheres::test::expect_config_error([&] { load_testbed(file.path()); });
    REQUIRE(e.key_path() == "lighting");
    REQUIRE_THAT(e.message(), Catch::Contains("unknown key 'lighting'"));
    REQUIRE(parse_testbed(config::Node::load_file(file.path()), {"lighting"}).name == "iss");
  }
}

TEST_CASE("a calibrated testbed: timing offsets, covariances and a measured speed of sound, checked", "[config][testbed]") {
  const std::string geometry = geometry_only();
  const std::string beacon1 = "- {id: 1, position: [0.00, 0.30, 1.80], pointing: [0.685189, 0.479632, -0.548151], ping_delay: 0.010}";
  REQUIRE(geometry.find(beacon1) != std::string::npos);
  auto with = [&](const std::string& beacon_extra, const std::string& top) {
    std::string text = geometry;
    std::string b = beacon1;
    b.insert(b.size() - 1, beacon_extra);
    text.replace(text.find(beacon1), beacon1.size(), b);
    return text + top;
  };
  {
    test::TempFile file("cal.yaml", with(", timing_offset: 3.5e-5, covariance: [[4e-8, 1e-9, 0], [1e-9, 9e-8, 0], [0, 0, 1e-7]]",
                                         "speed_of_sound: 345.1\ncalibration: {tool: sphere_calibrate}\n"));
    const Testbed tb = load_testbed(file.path());
    REQUIRE(tb.beacons[0].timing_offset == 3.5e-5);
    REQUIRE(tb.beacons[0].covariance(1, 1) == 9e-8);
    REQUIRE(tb.beacons[0].covariance(0, 1) == 1e-9);
    REQUIRE(tb.beacons[1].timing_offset == 0.0);          // absent: an uncalibrated beacon
    REQUIRE(tb.beacons[1].covariance.isZero());
    REQUIRE(tb.speed_of_sound() == 345.1);                 // measured, not c(T)
    REQUIRE(speed_of_sound_at(tb.temperature) == Approx(331.3 * std::sqrt(1.0 + 22.0 / 273.15)));
  }
  struct Bad {
    std::string beacon, top, key, says;
  };
  for (const Bad& bad : {Bad{", covariance: [[1e-8, 2e-8, 0], [0, 1e-8, 0], [0, 0, 1e-8]]", "", "beacons[0].covariance", "symmetric"},
                         Bad{", covariance: [[-1e-6, 0, 0], [0, 1e-8, 0], [0, 0, 1e-8]]", "", "beacons[0].covariance", "positive semi-definite"},
                         Bad{", timing_offset: 0.02", "", "beacons[0].timing_offset", "[-0.005, 0.005]"},
                         Bad{"", "speed_of_sound: 30\n", "speed_of_sound", "[300, 380]"},
                         Bad{"", "calibration: yes\n", "calibration", "expected a map"}}) {
    test::TempFile file("bad.yaml", with(bad.beacon, bad.top));
    const auto e = spheres::test::expect_config_error([&] { load_testbed(file.path()); });
    INFO(e.what());
    REQUIRE(e.key_path() == bad.key);
    REQUIRE_THAT(e.message(), Catch::Contains(bad.says));
  }
}
