// Testbed file loader: config/testbeds/*.yaml → Testbed, with full validation.
#include <algorithm>
#include <cmath>
#include <set>

#include <Eigen/Eigenvalues>

#include "spheres/model/testbed.hpp"

namespace spheres {
namespace {

using config::Node;
using config::Range;

LabTable read_table(const Node& n, const Testbed& tb) {
  n.expect_keys({"center_height", "carriage_mass", "carriage_inertia_z", "friction", "tilt"});
  LabTable t;
  const Node h = n.at("center_height");
  t.center_height = h.as_double();
  if (t.center_height <= tb.volume_min.z() || t.center_height >= tb.volume_max.z())
    h.fail("the table plane must lie inside the test volume");
  t.carriage_mass = n.at("carriage_mass").as_double(Range::non_negative());
  t.carriage_inertia_z = n.at("carriage_inertia_z").as_double(Range::non_negative());
  t.friction = n.at("friction").as_double(Range::closed(0.0, 0.1));
  t.tilt = n.at("tilt").as_vector(2, Range::closed(-0.1, 0.1));
  return t;
}

// A beacon's 3×3 position covariance [m²]: symmetric, positive semi-definite, 1σ under 1 m.
Mat3 read_covariance(const Node& n) {
  const Mat3 c = n.as_matrix(3, 3);
  if (!c.allFinite() || (c - c.transpose()).cwiseAbs().maxCoeff() > 1e-9 * std::max(1e-30, c.cwiseAbs().maxCoeff()))
    n.fail("a covariance must be a symmetric 3x3 matrix [m^2]");
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(c);
  if (eig.eigenvalues().minCoeff() < -1e-15 || eig.eigenvalues().maxCoeff() > 1.0)
    n.fail("a covariance must be positive semi-definite with 1-sigma under 1 m");
  return c;
}

}  // namespace

double speed_of_sound_at(double temperature_c) { return 331.3 * std::sqrt(1.0 + temperature_c / 273.15); }

double Testbed::speed_of_sound() const {
  return measured_speed_of_sound > 0.0 ? measured_speed_of_sound : speed_of_sound_at(temperature);
}

bool Testbed::inside(const Vec3& p, double margin) const {
  return ((p.array() - margin) >= volume_min.array()).all() && ((p.array() + margin) <= volume_max.array()).all();
}

Testbed parse_testbed(const Node& root, const std::vector<std::string>& extra_keys) {
  // `ultrasound` and `radio` are the plant's (plant/hardware_model.hpp, plant/scenario.hpp): known
  // keys, not read here.
  // `calibration` is sphere_calibrate's record of how a layout was obtained (informational).
  std::vector<std::string> keys = {"format", "name", "gravity", "volume", "temperature", "speed_of_sound", "beacons",
                                   "sphere_ping_delays", "table", "ultrasound", "radio", "calibration"};
  keys.insert(keys.end(), extra_keys.begin(), extra_keys.end());
  root.expect_keys(keys);
  const Node format = root.at("format");
  if (format.as_string() != "spheres-testbed/1")
    format.fail("unsupported format '" + format.as_string() + "' (expected spheres-testbed/1)");

  Testbed tb;
  tb.source = root.file();
  tb.name = root.at("name").as_string();
  tb.gravity = root.at("gravity").as_enum({"zero", "lab"}) == "lab" ? GravityMode::Lab : GravityMode::Zero;

  const Node vol = root.at("volume");
  vol.expect_keys({"min", "max"});
  tb.volume_min = vol.at("min").as_vec3();
  const Node vmax = vol.at("max");
  tb.volume_max = vmax.as_vec3();
  if (((tb.volume_max - tb.volume_min).array() < 0.5).any()) vmax.fail("the test volume must be at least 0.5 m on every side");
  tb.temperature = root.at("temperature").as_double(Range::closed(-40.0, 60.0));
  if (auto c = root.find("speed_of_sound")) tb.measured_speed_of_sound = c->as_double(Range::closed(300.0, 380.0));
  if (auto cal = root.find("calibration"))
    if (!cal->is_map()) cal->fail("expected a map (what produced this layout)");

  const Node beacons = root.at("beacons");
  if (!beacons.is_sequence() || beacons.size() != 5) beacons.fail("expected a list of 5 beacons (Section 3.2.2)");
  std::set<int> ids;
  for (const Node& b : beacons.elements()) {
    b.expect_keys({"id", "position", "pointing", "ping_delay", "timing_offset", "covariance"});
    Beacon bc;
    const Node id = b.at("id");
    bc.id = id.as_int(1, 5);
    if (!ids.insert(bc.id).second) id.fail("beacon " + std::to_string(bc.id) + " is listed twice");
    const Node pos = b.at("position");
    bc.position = pos.as_vec3();
    if (!tb.inside(bc.position)) pos.fail("beacon is outside the test volume");
    bc.pointing = b.at("pointing").as_unit_vec3();
    bc.ping_delay = b.at("ping_delay").as_double(Range::closed(0.0, 0.2));
    if (auto off = b.find("timing_offset")) bc.timing_offset = off->as_double(Range::closed(-0.005, 0.005));
    if (auto cov = b.find("covariance")) bc.covariance = read_covariance(*cov);
    tb.beacons.push_back(bc);
  }
  std::sort(tb.beacons.begin(), tb.beacons.end(), [](const Beacon& a, const Beacon& b) { return a.id < b.id; });

  const Eigen::VectorXd d = root.at("sphere_ping_delays").as_vector(3, Range::closed(0.0, 0.2));
  for (int i = 0; i < 3; ++i) tb.sphere_ping_delays[static_cast<std::size_t>(i)] = d[i];

  if (tb.gravity == GravityMode::Lab) {
    tb.table = read_table(root.at("table"), tb);
  } else if (auto t = root.find("table")) {
    t->fail("a table is only meaningful with gravity: lab");
  }
  return tb;
}

Testbed load_testbed(const std::string& path) { return parse_testbed(config::Node::load_file(path)); }

}  // namespace spheres
