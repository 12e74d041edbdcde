// PADS configuration: defaults are the reference's values (Sections 3.4.2, 3.4.3, 3.5) in SI, the
// `pads:` map of a maneuver table is read with strict keys and located errors, and the step-11
// bias table (config) reproduces the law it was calibrated from.
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "../support/config_error.hpp"
#include "../support/random.hpp"
#include "../support/temp_file.hpp"
#include "pads_harness.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/plant/ultrasound.hpp"

using namespace spheres;
using config::ConfigError;
using config::Node;
using estimation::FilterKind;
using estimation::parse_pads_config;

namespace {

estimation::PadsConfig parse(const std::string& text, const std::string& name = "table.yaml") {
  return parse_pads_config(Node::load_string(text, name).at("pads"));
}

constexpr double kDeg = M_PI / 180.0;

}  // namespace

TEST_CASE("pads defaults are the reference's values in SI", "[estimation][config]") {
  const estimation::PadsConfig c = estimation::default_pads_config();
  REQUIRE(c.filter == FilterKind::Thesis);
  // Section 3.5 steps 2, 3, 5, 9.
  REQUIRE(c.logic.range_min == Approx(0.20));
  REQUIRE(c.logic.range_max == Approx(2.90));
  REQUIRE(c.logic.min_receivers == 3);
  REQUIRE(c.logic.max_receiver_angle == Approx(60.0 * kDeg));
  REQUIRE(c.logic.max_transmitter_angle == Approx(45.0 * kDeg));
  // Eq. 3.57 Q = I, P(0) = I, Eq. 3.70 R = 25 I — in the reference's cm, here m.
  REQUIRE(c.thesis.q_position == Approx(1e-4));
  REQUIRE(c.thesis.q_velocity == Approx(1e-4));
  REQUIRE(c.thesis.p0_position == Approx(1e-4));
  REQUIRE(c.thesis.p0_velocity == Approx(1e-4));
  REQUIRE(c.thesis.range_variance == Approx(25.0 * 1e-4));
  // The shipped bias table is loaded.
  REQUIRE_FALSE(c.bias_table.empty());
  REQUIRE(c.bias_table_source.find("pads/bias_table.yaml") != std::string::npos);
}

TEST_CASE("parse_pads_config reads the filter choice and overrides", "[estimation][config]") {
  const auto c = parse("pads: {filter: mekf, acquire: false, mekf: {range_sigma: 0.004, inter_sphere: false},\n"
                       "       logic: {max_receiver_angle: 0.9}, thesis: {range_variance: 0.001}}\n");
  REQUIRE(c.filter == FilterKind::Mekf);
  REQUIRE_FALSE(c.acquire);
  REQUIRE(c.mekf.range_sigma == 0.004);
  REQUIRE_FALSE(c.mekf.inter_sphere);
  REQUIRE(c.logic.max_receiver_angle == 0.9);
  REQUIRE(c.thesis.range_variance == 0.001);
  REQUIRE(c.logic.range_max == Approx(2.90));  // untouched keys keep their defaults
  REQUIRE_FALSE(c.bias_table.empty());
  REQUIRE(parse("pads: {filter: thesis}\n").filter == FilterKind::Thesis);
  REQUIRE(parse("pads: {bias_table: none}\n").bias_table.empty());
  REQUIRE_FALSE(parse("pads: {bias_table: bias_table}\n").bias_table.empty());
}

TEST_CASE("parse_pads_config rejects bad input at its place", "[estimation][config]") {
  SECTION("unknown key, with a suggestion") {
    const auto e = spheres::test::expect_config_error([] { parse("x: 1\npads:\n  filtre: mekf\n"); });
    REQUIRE(e.where().file == "table.yaml");
    REQUIRE(e.where().line == 3);
    REQUIRE_THAT(e.what(), Catch::Contains("filtre") && Catch::Contains("filter"));
  }
  SECTION("unknown filter") {
    const auto e = spheres::test::expect_config_error([] { parse("pads:\n  filter: ukf\n"); });
    REQUIRE(e.key_path() == "pads.filter");
    REQUIRE(e.where().line == 2);
    REQUIRE(e.where().column == 11);
  }
  SECTION("out of range, nested") {
    const auto e = spheres::test::expect_config_error([] { parse("pads:\n  mekf:\n    range_sigma: -1\n"); });
    REQUIRE(e.key_path() == "pads.mekf.range_sigma");
    REQUIRE(e.where().line == 3);
  }
  SECTION("wrong type") {
    const auto e = spheres::test::expect_config_error([] { parse("pads: {thesis: {q_position: lots}}\n"); });
    REQUIRE(e.key_path() == "pads.thesis.q_position");
  }
  SECTION("range gate upside down") {
    const auto e = spheres::test::expect_config_error([] { parse("pads: {logic: {range_min: 3.0}}\n"); });
    REQUIRE(e.key_path() == "pads.logic.range_min");
  }
  SECTION("missing bias table file") {
    const auto e = spheres::test::expect_config_error([] { parse("pads:\n  bias_table: nowhere/table.yaml\n", "/tmp/t.yaml"); });
    REQUIRE(e.key_path() == "pads.bias_table");
    REQUIRE(e.where().line == 2);
  }
  SECTION("not a map") {
    const auto e = spheres::test::expect_config_error([] { parse("pads: [1, 2]\n"); });
    REQUIRE(e.key_path() == "pads");
  }
}

TEST_CASE("pads: re-acquisition and gyro-saturation keys", "[estimation][config]") {
  const estimation::PadsConfig d = estimation::default_pads_config();
  REQUIRE(d.thesis.reacquire_after == 3);
  REQUIRE(d.mekf.reacquire_after == 4);
  REQUIRE(d.mekf.reacquire_min_used == 0.5);
  REQUIRE(d.saturation.torque_sigma == 0.1);
  REQUIRE(d.saturation.accel_sigma == 0.05);
  REQUIRE(d.saturation.rate_sigma0 == 0.02);
  const auto c = parse("pads: {thesis: {reacquire_after: 5}, mekf: {reacquire_min_used: 0.3},\n"
                       "       saturation: {torque_sigma: 0.2, accel_sigma: 0.1, rate_sigma0: 0.05}}\n");
  REQUIRE(c.thesis.reacquire_after == 5);
  REQUIRE(c.mekf.reacquire_min_used == 0.3);
  REQUIRE(c.saturation.torque_sigma == 0.2);
  REQUIRE(c.saturation.accel_sigma == 0.1);
  REQUIRE(c.saturation.rate_sigma0 == 0.05);
  SECTION("reacquire_after must be a count of at least 1") {
    const auto e = spheres::test::expect_config_error([] { parse("pads:\n  thesis:\n    reacquire_after: 0\n"); });
    REQUIRE(e.key_path() == "pads.thesis.reacquire_after");
    REQUIRE(e.where().line == 3);
  }
  SECTION("reacquire_after is an integer") {
    const auto e = spheres::test::expect_config_error([] { parse("pads: {thesis: {reacquire_after: 2.5}}\n"); });
    REQUIRE(e.key_path() == "pads.thesis.reacquire_after");
  }
  SECTION("a fraction above 1") {
    const auto e = spheres::test::expect_config_error([] { parse("pads: {mekf: {reacquire_min_used: 1.5}}\n"); });
    REQUIRE(e.key_path() == "pads.mekf.reacquire_min_used");
  }
  SECTION("unknown saturation key, with a suggestion") {
    const auto e = spheres::test::expect_config_error([] { parse("pads:\n  saturation:\n    torque_sigm: 0.1\n"); });
    REQUIRE(e.where().line == 3);
    REQUIRE_THAT(e.what(), Catch::Contains("torque_sigm") && Catch::Contains("torque_sigma"));
  }
  SECTION("negative sigma") {
    const auto e = spheres::test::expect_config_error([] { parse("pads: {saturation: {accel_sigma: -1}}\n"); });
    REQUIRE(e.key_path() == "pads.saturation.accel_sigma");
  }
}

TEST_CASE("bias table: trilinear lookup is exact for multilinear data and clamps outside", "[estimation][config][step11]") {
  const std::vector<double> phi = {0.0, 0.5, 1.0}, psi = {0.0, 0.4, 0.8, 1.2}, range = {0.2, 1.0, 3.0};
  auto law = [](double a, double b, double r) { return 0.01 * a + 0.002 * b - 0.001 * r + 0.003 * a * b * r + 0.0005; };
  std::vector<double> values;
  for (double a : phi)
    for (double b : psi)
      for (double r : range) values.push_back(law(a, b, r));
  const estimation::BiasTable t(phi, psi, range, values);
  test::Random rnd(7);
  for (int i = 0; i < 200; ++i) {
    const double a = rnd.uniform(0.0, 1.0), b = rnd.uniform(0.0, 1.2), r = rnd.uniform(0.2, 3.0);
    REQUIRE(t(a, b, r) == Approx(law(a, b, r)).margin(1e-15));
  }
  REQUIRE(t(-1.0, 0.4, 1.0) == Approx(law(0.0, 0.4, 1.0)));  // clamped at the edges
  REQUIRE(t(2.0, 9.0, 9.0) == Approx(law(1.0, 1.2, 3.0)));
  REQUIRE(t(NAN, 0.1, 1.0) == 0.0);
  REQUIRE(estimation::BiasTable()(0.3, 0.3, 1.0) == 0.0);
  REQUIRE_THROWS_AS(estimation::BiasTable({0.0}, psi, range, values), std::invalid_argument);
}

TEST_CASE("bias table: malformed files are located errors", "[estimation][config][step11]") {
  const std::string head = "format: spheres-pads-bias/1\nsource: test\nphi: [0, 1]\npsi: [0, 1]\nrange: [0.2, 3]\n";
  auto load = [](const std::string& text) { return estimation::parse_bias_table(Node::load_string(text, "b.yaml")); };
  REQUIRE(load(head + "bias: [[[0, 0], [0, 0]], [[0, 0], [0, 0.01]]]\n")(1.0, 1.0, 3.0) == Approx(0.01));
  SECTION("wrong shape") {
    const auto e = spheres::test::expect_config_error([&] { load(head + "bias: [[[0, 0], [0, 0]]]\n"); });
    REQUIRE(e.key_path() == "bias");
  }
  SECTION("wrong row length") {
    const auto e = spheres::test::expect_config_error([&] { load(head + "bias: [[[0, 0], [0, 0]], [[0, 0], [0]]]\n"); });
    REQUIRE(e.key_path() == "bias[1][1]");
    REQUIRE(e.where().line == 6);
  }
  SECTION("nodes not increasing") {
    const auto e = spheres::test::expect_config_error([] {
      estimation::parse_bias_table(Node::load_string("format: spheres-pads-bias/1\nphi: [0, 1, 0.5]\n", "b.yaml"));
    });
    REQUIRE(e.key_path() == "phi[2]");
  }
  SECTION("unknown format") {
    const auto e = spheres::test::expect_config_error([] { estimation::parse_bias_table(Node::load_string("format: other/1\n", "b.yaml")); });
    REQUIRE(e.key_path() == "format");
  }
}

TEST_CASE("the shipped bias table reproduces the plant's documented bias law", "[estimation][config][step11]") {
  // The table is flight configuration; the law it was calibrated from is the plant's (3.3.2:
  // the bias depends on φ, ψ and range). Within the nodes, trilinear interpolation of the
  // (1 − cos) laws is good to the curvature term h²/8 · max|f''| ≈ 0.1 mm for 10° nodes.
  plant::PlantScenario sc;
  plant::load_plant_testbed(config::resolve("testbeds", "iss"), sc);
  const plant::Ultrasound us(sc.testbed, sc.ultrasound, plant::RandomStream(1, 2));
  const estimation::BiasTable table = estimation::default_pads_config().bias_table;
  test::Random rnd(8);
  for (int i = 0; i < 500; ++i) {
    plant::PathGeometry g;
    const double phi = rnd.uniform(0.0, 75.0) * kDeg, psi = rnd.uniform(0.0, 80.0) * kDeg;
    g.range = rnd.uniform(0.2, 2.9);
    g.cos_phi = std::cos(phi);
    g.cos_psi = std::cos(psi);
    REQUIRE(table(phi, psi, g.range) == Approx(us.bias(g)).margin(1.2e-4));
  }
}

TEST_CASE("make_estimator honours pads.filter and checks its inputs", "[estimation][config]") {
  const auto sc = test::pads_scenario("pads_drift.yaml");
  const auto& v = sc.spheres[0].vehicle;
  REQUIRE(std::string(estimation::make_estimator(test::pads_config(FilterKind::Thesis), v, sc.testbed, 1)->name()) == "thesis");
  REQUIRE(std::string(estimation::make_estimator(test::pads_config(FilterKind::Mekf), v, sc.testbed, 2)->name()) == "mekf");
  REQUIRE_THROWS_AS(estimation::make_estimator(test::pads_config(FilterKind::Mekf), v, sc.testbed, 4), std::invalid_argument);
  VehicleModel empty = v;
  empty.faces.clear();
  REQUIRE_THROWS_AS(estimation::make_estimator(test::pads_config(FilterKind::Thesis), empty, sc.testbed, 1), std::invalid_argument);
}
