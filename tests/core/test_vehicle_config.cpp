// Vehicle files: the shipped geometry equals the reference's tables, and every malformed file is
// rejected with file, line, column and key path.
#include <string>

#include <catch2/catch.hpp>

#include "../support/config_error.hpp"
#include "../support/temp_file.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/model/vehicle.hpp"

using namespace spheres;

namespace {

const std::string kFlight = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/flight.yaml";
const std::string kPrototype = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/prototype.yaml";

struct Row {
  int id;
  double pos_cm[3];
  double force[3];
  double torque[3];
};

// Table 2.3 (flight), as printed: position [cm], force direction, torque direction.
const Row kTable23[12] = {
    {1, {-5.2, 0.0, 9.7}, {1, 0, 0}, {0, 1, 0}},    {2, {-5.2, 0.0, -9.7}, {1, 0, 0}, {0, -1, 0}},
    {3, {9.7, -5.2, 0.0}, {0, 1, 0}, {0, 0, 1}},    {4, {-9.7, -5.2, 0.0}, {0, 1, 0}, {0, 0, -1}},
    {5, {0.0, 9.7, -5.2}, {0, 0, 1}, {1, 0, 0}},    {6, {0.0, -9.7, -5.2}, {0, 0, 1}, {-1, 0, 0}},
    {7, {5.2, 0.0, 9.7}, {-1, 0, 0}, {0, -1, 0}},   {8, {5.2, 0.0, -9.7}, {-1, 0, 0}, {0, 1, 0}},
    {9, {9.7, 5.2, 0.0}, {0, -1, 0}, {0, 0, -1}},   {10, {-9.7, 5.2, 0.0}, {0, -1, 0}, {0, 0, 1}},
    {11, {0.0, 9.7, 5.2}, {0, 0, -1}, {-1, 0, 0}},  {12, {0.0, -9.7, 5.2}, {0, 0, -1}, {1, 0, 0}},
};

// Table 2.1 (prototype), as printed.
const Row kTable21[12] = {
    {1, {1.9, -8.0, -8.0}, {-1, 0, 0}, {0, 0.707, -0.707}}, {2, {-1.9, -8.0, -8.0}, {1, 0, 0}, {0, -0.707, 0.707}},
    {3, {-8.0, -1.9, -8.0}, {0, 1, 0}, {0.707, 0, -0.707}}, {4, {-8.0, 1.9, -8.0}, {0, -1, 0}, {-0.707, 0, 0.707}},
    {5, {8.0, -8.0, 1.9}, {0, 0, -1}, {0.707, 0.707, 0}},   {6, {8.0, -8.0, -1.9}, {0, 0, 1}, {-0.707, -0.707, 0}},
    {7, {8.0, 1.9, 8.0}, {0, -1, 0}, {0.707, 0, -0.707}},   {8, {8.0, -1.9, 8.0}, {0, 1, 0}, {-0.707, 0, 0.707}},
    {9, {-8.0, 8.0, 1.9}, {0, 0, -1}, {-0.707, -0.707, 0}}, {10, {-8.0, 8.0, -1.9}, {0, 0, 1}, {0.707, 0.707, 0}},
    {11, {1.9, 8.0, 8.0}, {-1, 0, 0}, {0, -0.707, 0.707}},  {12, {-1.9, 8.0, 8.0}, {1, 0, 0}, {0, 0.707, -0.707}},
};

void check_table(const VehicleModel& v, const Row (&table)[12]) {
  for (const Row& row : table) {
    const Thruster& t = v.thruster(row.id);
    INFO("thruster " << row.id);
    REQUIRE(t.id == row.id);
    for (int k = 0; k < 3; ++k) {
      REQUIRE(t.position[k] == Approx(row.pos_cm[k] / 100.0).margin(1e-12));  // cm → m
      REQUIRE(t.direction[k] == Approx(row.force[k]).margin(1e-12));
    }
    // The table's "resultant torque direction" is r × f normalised (printed to three decimals).
    const Vec3 td = t.position.cross(t.direction).normalized();
    for (int k = 0; k < 3; ++k) REQUIRE(td[k] == Approx(row.torque[k]).margin(1e-3));
  }
}

}  // namespace

TEST_CASE("flight.yaml reproduces Table 2.3 and pairs (i, i+6)", "[config][vehicle]") {
  const VehicleModel v = load_vehicle(kFlight);
  REQUIRE(v.name == "flight");
  REQUIRE(v.geometry == "flight");
  check_table(v, kTable23);
  for (int i = 0; i < 6; ++i) {
    REQUIRE(v.pairs[static_cast<std::size_t>(i)].positive == i + 1);  // Eqs. 2.16–2.21
    REQUIRE(v.pairs[static_cast<std::size_t>(i)].negative == i + 7);
  }
  REQUIRE(v.mass == 3.6);                    // docs/DESIGN.md §1 vehicle defaults
  REQUIRE(v.shell_diameter == 0.21);
  REQUIRE(v.solenoid_delay == 0.005);
  REQUIRE(v.thrust == Approx(0.1).margin(0.005));
  REQUIRE(v.faces.size() == 6);
  REQUIRE(v.receiver_count() == 24);          // Section 3.2.2: four per face
  REQUIRE(v.imu.max_sample_rate == 100.0);
  REQUIRE(v.imu.gyro_range == Approx(50.0 * 3.14159265358979 / 180.0).epsilon(1e-9));
}

TEST_CASE("prototype.yaml reproduces Table 2.1 and pairs (i, i+1)", "[config][vehicle]") {
  const VehicleModel v = load_vehicle(kPrototype);
  REQUIRE(v.geometry == "prototype");
  check_table(v, kTable21);
  for (int i = 0; i < 6; ++i) {
    REQUIRE(v.pairs[static_cast<std::size_t>(i)].positive == 2 * i + 1);  // Eqs. 2.6–2.11
    REQUIRE(v.pairs[static_cast<std::size_t>(i)].negative == 2 * i + 2);
  }
  REQUIRE(v.receiver_count() == 18);  // three per face (Section 3.3.2)
}

TEST_CASE("receiver faces follow the sensor-plane convention of Fig. 3-4", "[config][vehicle]") {
  for (const auto& path : {kFlight, kPrototype}) {
    const VehicleModel v = load_vehicle(path);
    for (const ReceiverFace& f : v.faces) {
      INFO(path << " face " << f.name);
      // Γ is a rotation whose w column is p, the outward normal, along s_i (Section 3.3.2).
      REQUIRE((f.gamma.transpose() * f.gamma - Mat3::Identity()).norm() < 1e-12);
      REQUIRE(f.gamma.determinant() == Approx(1.0));
      REQUIRE((f.normal() - f.center.normalized()).norm() < 1e-12);
      for (const Vec3& r : f.receivers_body) REQUIRE((r - f.center).dot(f.normal()) == Approx(0.0).margin(1e-12));
    }
    // The receivers of opposite faces mirror each other: one normal per body axis and sign.
    Vec3 sum = Vec3::Zero();
    for (const ReceiverFace& f : v.faces) sum += f.normal();
    REQUIRE(sum.norm() < 1e-12);
  }
}

TEST_CASE("names resolve to the shipped files, unknown names list the known ones", "[config][vehicle]") {
  REQUIRE(config::resolve("vehicles", "flight").find("vehicles/flight.yaml") != std::string::npos);
  const auto e = spheres::test::expect_config_error([] { config::resolve("vehicles", "flihgt"); });
  REQUIRE_THAT(e.what(), Catch::Contains("unknown vehicle 'flihgt'") && Catch::Contains("flight") &&
                             Catch::Contains("prototype"));
  REQUIRE_THROWS_AS(config::resolve("vehicles", "/no/such/file.yaml"), config::ConfigError);
}

TEST_CASE("malformed vehicle files name file, line, column and key path", "[config][vehicle]") {
  const std::string good = test::read_text(kFlight);
  struct Case {
    const char* what;
    std::string from, to;   // text replaced in flight.yaml
    std::string key_path;   // expected key path
    std::string message;    // expected part of the message
    std::string at;         // the error's expected location: first occurrence of this in the bad file
  };
  const std::vector<Case> cases = {
      {"wrong type", "mass: 3.6 ", "mass: heavy ", "mass", "expected a number, got 'heavy'", "heavy"},
      {"out of range", "mass: 3.6 ", "mass: -1.0 ", "mass", "out of range", "-1.0"},
      {"unknown key", "shell_diameter: 0.21", "shell_diametr: 0.21", "shell_diametr",
       "unknown key 'shell_diametr' (did you mean shell_diameter?)", "shell_diametr"},
      {"missing key", "  solenoid_delay: 0.005     # s, τ (Section 2.2)\n", "", "thrusters",
       "missing required key 'solenoid_delay'", "  thrust: 0.097"},
      {"bad matrix shape", "[0.0, 0.0, 0.0214]]", "[0.0, 0.0214]]", "inertia[2]", "row of 3 numbers", "[0.0, 0.0214]]"},
      {"bad vector length", "[-0.052,  0.000,  0.097], direction: [ 1,  0,  0]}", "[-0.052,  0.097], direction: [ 1,  0,  0]}",
       "thrusters.table[0].position", "expected a list of 3 numbers, got 2", "[-0.052,  0.097]"},
      {"non-unit direction", "{id: 3,  position: [ 0.097, -0.052,  0.000], direction: [ 0,  1,  0]}",
       "{id: 3,  position: [ 0.097, -0.052,  0.000], direction: [ 0,  2,  0]}", "thrusters.table[2].direction",
       "unit vector", "[ 0,  2,  0]"},
      {"thruster listed twice", "{id: 12,", "{id: 11,", "thrusters.table[11].id", "listed twice", "11, position: [ 0.000, -0.097"},
      {"negative thrust", "thrust: 0.097 ", "thrust: -0.1 ", "thrusters.thrust", "out of range", "-0.1"},
      // Zero or denormal physical constants: the dynamics divide by them (values that cannot make sense).
      {"zero thrust", "thrust: 0.097 ", "thrust: 0.0e+0 ", "thrusters.thrust", "out of range [0.0001, 10]", "0.0e+0"},
      {"denormal thrust", "thrust: 0.097 ", "thrust: 4e-320 ", "thrusters.thrust", "denormal", "4e-320"},
      {"vanishing inertia", "[[0.0230, 0.0, 0.0], [0.0, 0.0242, 0.0], [0.0, 0.0, 0.0214]]",
       "[[1e-300, 0.0, 0.0], [0.0, 1e-300, 0.0], [0.0, 0.0, 1e-300]]", "inertia", "smallest principal moment", "[[1e-300"},
      {"no propellant", "initial_mass: 0.172 ", "initial_mass: 0e+0 ", "propellant.initial_mass", "out of range", "0e+0"},
      {"zero gyro range", "gyro_range: 0.872664626", "gyro_range: 0.0e0", "imu.gyro_range", "out of range", "0.0e0"},
      {"denormal gyro range", "gyro_range: 0.872664626", "gyro_range: 1e-310", "imu.gyro_range", "denormal", "1e-310"},
      {"pair not back to back", "[[1, 7], [2, 8]", "[[1, 8], [2, 7]", "thrusters.pairs[0]", "line of action", "[1, 8]"},
      {"asymmetric inertia", "[[0.0230, 0.0, 0.0], [0.0, 0.0242", "[[0.0230, 0.001, 0.0], [0.0, 0.0242", "inertia",
       "symmetric", "[[0.0230, 0.001"},
      {"bad face axes", "u: [0, 1, 0], v: [0, 0, 1]}", "u: [0, 0, 1], v: [0, 1, 0]}", "receivers.faces[0].v",
       "outward normal", "[0, 1, 0]}"},
      {"unknown transmitter face", "transmitter_face: +x", "transmitter_face: +w", "receivers.transmitter_face",
       "no receiver face is named '+w'", "+w"},
      {"wrong format", "format: spheres-vehicle/1", "format: spheres-vehicle/9", "format", "unsupported format",
       "spheres-vehicle/9"},
      {"gyro not on its axis", "{axis: [0, 1, 0], position: [0.010", "{axis: [0, 0, 1], position: [0.010", "imu.gyros[1].axis",
       "parallel to body axis y", "[0, 0, 1], position: [0.010"},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    const auto pos = good.find(c.from);
    REQUIRE(pos != std::string::npos);
    std::string bad = good;
    bad.replace(pos, c.from.size(), c.to);
    test::TempFile file("bad_vehicle.yaml", bad);
    const auto e = spheres::test::expect_config_error([&] { load_vehicle(file.path()); });
    INFO(e.what());
    REQUIRE(e.where().file == file.path());
    REQUIRE(e.key_path() == c.key_path);
    REQUIRE_THAT(e.message(), Catch::Contains(c.message));
    // For the missing key the location is the parent map, which starts at its first key.
    const std::string& at = c.at;
    const std::string search_in = bad;
    int line = test::line_of(search_in, at), col = test::column_of(search_in, at);
    if (c.what == std::string("missing key")) col = test::column_of(search_in, "thrust: 0.097");
    if (c.what == std::string("bad face axes")) {  // second occurrence: the first face's v
      const auto p = bad.find("name: +x, center");
      const auto q = bad.find("[0, 1, 0]}", p);
      line = test::line_of(bad.substr(0, q) + "@", "@");
      col = static_cast<int>(q - bad.rfind('\n', q));
    }
    REQUIRE(e.where().line == line);
    REQUIRE(e.where().column == col);
    // what() is the one-line form "file:line:col: key.path: message".
    REQUIRE(std::string(e.what()) == file.path() + ":" + std::to_string(line) + ":" + std::to_string(col) + ": " +
                                         c.key_path + ": " + e.message());
  }
}

TEST_CASE("the plant's hardware_model section is a known key core does not read", "[config][vehicle]") {
  // How one unit deviates from the nominal model is the plant's (plant/hardware_model.hpp,
  // tests/plant/test_hardware_model.cpp): flight code loads the same file without it.
  const std::string good = test::read_text(kFlight);
  const auto pos = good.find("hardware_model:");
  REQUIRE(pos != std::string::npos);
  const std::string nominal = good.substr(0, pos);
  {
    test::TempFile file("no_hardware.yaml", nominal);
    const VehicleModel v = load_vehicle(file.path());
    REQUIRE(v.name == "flight");
    REQUIRE(v.source == file.path());
  }
  {
    test::TempFile file("odd_hardware.yaml", nominal + "hardware_model: {not: [read, here]}\n");
    REQUIRE(load_vehicle(file.path()).name == "flight");
  }
  {
    test::TempFile file("typo.yaml", nominal + "hardware_modle: {}\n");
    const auto e = spheres::test::expect_config_error([&] { load_vehicle(file.path()); });
    REQUIRE(e.key_path() == "hardware_modle");
    REQUIRE_THAT(e.message(), Catch::Contains("did you mean hardware_model?"));
  }
  // parse_vehicle reads a document already loaded (the plant reads its section from the same one).
  const VehicleModel v = parse_vehicle(config::Node::load_file(kFlight));
  REQUIRE(v.source == kFlight);
  REQUIRE(v.receiver_count() == 24);
}
