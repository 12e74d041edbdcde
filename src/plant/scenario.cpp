#include "spheres/plant/scenario.hpp"

#include <cmath>
#include <filesystem>
#include <set>

#include "spheres/config/documents.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/config/table_keys.hpp"

namespace spheres::plant {

using config::Node;
using config::Range;

namespace {

InitialState read_initial_state(const Node& n) {
  n.expect_keys({"position", "velocity", "quaternion", "rate"});
  InitialState s;
  s.position = n.at("position").as_vec3();
  if (auto v = n.find("velocity")) s.velocity = v->as_vec3(Range::closed(-2.0, 2.0));
  if (auto q = n.find("quaternion")) {
    const Vec4 c = q->as_vector(4);
    if (std::fabs(c.norm() - 1.0) > 1e-6) q->fail("quaternion must have unit length (|q| = " + std::to_string(c.norm()) + ")");
    s.attitude = Quaternion(c);
  }
  if (auto w = n.find("rate")) s.rate = w->as_vec3(Range::closed(-3.0, 3.0));
  return s;
}

// A sphere's `faults:` list: thruster faults (plant/thrusters.hpp) and sensor, beacon and radio
// faults (SensorFault), each from `at` (default 0) and, for the latter, until `until`.
void read_faults(const Node& n, const SphereSetup& s, const Testbed& tb, std::vector<ThrusterFault>& thrusters,
                 std::vector<SensorFault>& sensors) {
  if (!n.is_sequence()) n.fail("expected a list of faults");
  for (const Node& f : n.elements()) {
    const std::string type = f.at("type").as_enum({"stuck_open", "stuck_closed", "weak", "beacon_dead", "face_dead",
                                                   "accel_bias_step", "gyro_bias_step", "radio_loss", "gyro_saturation",
                                                   "clock_jump"});
    const double at = f.find("at") ? f.at("at").as_double(Range::non_negative()) : 0.0;
    if (type == "stuck_open" || type == "stuck_closed" || type == "weak") {
      f.expect_keys({"thruster", "type", "factor", "at"});
      ThrusterFault tf;
      tf.thruster = f.at("thruster").as_int(1, kThrusterCount);
      tf.type = type == "stuck_open" ? FaultType::StuckOpen : type == "stuck_closed" ? FaultType::StuckClosed : FaultType::Weak;
      if (tf.type == FaultType::Weak) {
        tf.factor = f.at("factor").as_double(Range{0.0, 1.0, true, false});
      } else if (auto fac = f.find("factor")) {
        fac->fail("'factor' applies only to type weak");
      }
      tf.at = at;
      thrusters.push_back(tf);
      continue;
    }
    SensorFault sf;
    sf.at = at;
    if (auto u = f.find("until")) {
      sf.until = u->as_double(Range::non_negative());
      if (sf.until <= sf.at) u->fail("'until' must come after 'at' (" + std::to_string(sf.at) + " s)");
    }
    if (type == "beacon_dead") {
      f.expect_keys({"type", "beacon", "at", "until"});
      sf.type = SensorFaultType::BeaconDead;
      sf.index = f.at("beacon").as_int(1, static_cast<int>(tb.beacons.size()));
    } else if (type == "face_dead") {
      f.expect_keys({"type", "face", "at", "until"});
      sf.type = SensorFaultType::FaceDead;
      const Node face = f.at("face");
      const std::string name = face.as_string();
      sf.index = -1;
      for (std::size_t i = 0; i < s.vehicle.faces.size(); ++i)
        if (s.vehicle.faces[i].name == name) sf.index = static_cast<int>(i);
      if (sf.index < 0) face.fail("the vehicle has no receiver face '" + name + "'");
    } else if (type == "accel_bias_step" || type == "gyro_bias_step") {
      f.expect_keys({"type", "axis", "step", "at", "until"});
      const bool accel = type == "accel_bias_step";
      sf.type = accel ? SensorFaultType::AccelBiasStep : SensorFaultType::GyroBiasStep;
      sf.index = f.at("axis").as_enum({"x", "y", "z"})[0] - 'x';
      sf.value = f.at("step").as_double(accel ? Range::closed(-1.0, 1.0) : Range::closed(-1.0, 1.0));
    } else if (type == "gyro_saturation") {
      // The gyro's range shrinks to `range`: readings clip there and carry the saturated flag, as
      // the IMU does at its own range (imu_model.hpp); the flight software's modelled rate takes over.
      f.expect_keys({"type", "axis", "range", "at", "until"});
      sf.type = SensorFaultType::GyroSaturation;
      sf.index = f.at("axis").as_enum({"x", "y", "z"})[0] - 'x';
      sf.value = f.at("range").as_double(Range{0.0, s.vehicle.imu.gyro_range, false, true});
    } else if (type == "clock_jump") {
      // The clock that stamps this sphere's sensor data (IMU samples, the IR flash, its times of
      // flight) jumps by `step` seconds at `at` and stays off; the flight computer's own clock
      // (Hardware::now_us, which its scheduler and radio follow) does not.
      f.expect_keys({"type", "step", "at"});
      sf.type = SensorFaultType::ClockJump;
      const Node step = f.at("step");
      sf.value = step.as_double(Range::closed(-3600.0, 3600.0));
      if (std::fabs(sf.value) < 1e-3) step.fail("a clock jump of less than 1 ms is no jump (the stamps are in microseconds)");
      if (sf.at + sf.value < 0.0) step.fail("the jump would stamp data before power-on (at + step < 0)");
    } else {  // radio_loss
      f.expect_keys({"type", "at", "until"});
      sf.type = SensorFaultType::RadioLoss;
    }
    sensors.push_back(sf);
  }
}

}  // namespace

void load_plant_testbed(const std::string& path, PlantScenario& sc, config::Documents* docs) {
  const Node root = config::load_document(path, docs);
  sc.testbed = parse_testbed(root);
  sc.ultrasound = parse_ultrasound_model(root);
  const Node radio = root.at("radio");
  radio.expect_keys({"sts", "stl"});
  sc.sts = parse_radio_channel(radio.at("sts"));
  sc.stl = parse_radio_channel(radio.at("stl"));
}

void load_plant_vehicle(const std::string& path, SphereSetup& s, config::Documents* docs) {
  const Node root = config::load_document(path, docs);
  s.vehicle = parse_vehicle(root);
  s.hardware = parse_hardware_model(root, s.vehicle);
}

PlantScenario parse_plant_scenario(const Node& root, config::Documents* docs) {
  root.expect_keys(config::table_keys());
  PlantScenario sc;
  const Node tb_node = root.at("testbed");
  load_plant_testbed(config::resolve_reference(tb_node, "testbeds"), sc, docs);
  SphereSetup default_unit;  // the table's vehicle: nominal model + hardware model
  load_plant_vehicle(config::resolve_reference(root.at("vehicle"), "vehicles"), default_unit, docs);

  if (auto sim = root.find("simulation")) {
    sim->expect_keys({"seed", "duration_limit", "gravity", "target_tolerance", "true_testbed"});
    // The layout as it really is (docs/DESIGN.md §8): the plant flies this one while the flight
    // software keeps the table's `testbed:` (the nominal layout, as taped). Same room: the volume,
    // the gravity and the lab table must agree; beacons, their latencies, the air and the
    // ultrasound and radio models may differ.
    if (auto tt = sim->find("true_testbed")) {
      PlantScenario truth;
      load_plant_testbed(config::resolve_reference(*tt, "testbeds"), truth, docs);
      const Testbed& nominal = sc.testbed;
      if (truth.testbed.gravity != nominal.gravity)
        tt->fail("the true testbed's gravity differs from testbed '" + nominal.name + "'");
      if ((truth.testbed.volume_min - nominal.volume_min).cwiseAbs().maxCoeff() > 1e-9 ||
          (truth.testbed.volume_max - nominal.volume_max).cwiseAbs().maxCoeff() > 1e-9)
        tt->fail("the true testbed's volume differs from testbed '" + nominal.name + "' (the same room is expected)");
      if (nominal.gravity == GravityMode::Lab && truth.testbed.table.center_height != nominal.table.center_height)
        tt->fail("the true testbed's table height differs from testbed '" + nominal.name + "'");
      sc.nominal_testbed_source = nominal.source;  // before `nominal` (a reference) is overwritten
      sc.testbed = truth.testbed;
      sc.ultrasound = truth.ultrasound;
      sc.sts = truth.sts;
      sc.stl = truth.stl;
    }
    if (auto seed = sim->find("seed")) sc.seed = static_cast<std::uint64_t>(seed->as_int(0, 2147483647));
    if (auto g = sim->find("gravity")) {
      const bool lab = g->as_enum({"zero", "lab"}) == "lab";
      if (lab != (sc.testbed.gravity == GravityMode::Lab))
        g->fail("gravity '" + g->as_string() + "' does not match testbed '" + sc.testbed.name + "'");
    }
  }

  const Node spheres = root.at("spheres");
  if (!spheres.is_sequence() || spheres.size() < 1 || spheres.size() > 3) spheres.fail("expected a list of 1 to 3 spheres");
  std::set<int> ids;
  for (const Node& s : spheres.elements()) {
    s.expect_keys(config::table_sphere_keys());
    SphereSetup setup;
    const Node id = s.at("id");
    setup.id = id.as_int(1, 3);
    if (!ids.insert(setup.id).second) id.fail("sphere " + std::to_string(setup.id) + " is listed twice");
    setup.vehicle = default_unit.vehicle;
    setup.hardware = default_unit.hardware;
    if (auto v = s.find("vehicle")) load_plant_vehicle(config::resolve_reference(*v, "vehicles"), setup, docs);
    const Node init = s.at("true_initial_state");
    setup.initial = read_initial_state(init);
    const Node pos = init.at("position");
    const double radius = 0.5 * setup.vehicle.shell_diameter;
    if (!sc.testbed.inside(setup.initial.position, radius))
      pos.fail("the sphere (radius " + std::to_string(radius) + " m) would start inside a wall of the test volume");
    if (sc.testbed.gravity == GravityMode::Lab) {
      if (std::fabs(setup.initial.position.z() - sc.testbed.table.center_height) > 1e-6)
        pos.fail("on the lab table the sphere centre must be at z = " + std::to_string(sc.testbed.table.center_height));
      const Quaternion& q = setup.initial.attitude;
      if (std::hypot(q.q1(), q.q2()) > 1e-6)
        init.at("quaternion").fail("on the lab table the attitude must be a rotation about z (q1 = q2 = 0)");
      if (std::fabs(setup.initial.velocity.z()) > 0 || std::hypot(setup.initial.rate.x(), setup.initial.rate.y()) > 0)
        init.fail("on the lab table only planar velocity and yaw rate are possible");
    }
    for (const SphereSetup& other : sc.spheres) {
      const double gap = (other.initial.position - setup.initial.position).norm();
      if (gap < radius + 0.5 * other.vehicle.shell_diameter)
        pos.fail("the sphere would start inside sphere " + std::to_string(other.id));
    }
    if (auto f = s.find("faults")) read_faults(*f, setup, sc.testbed, setup.faults, setup.sensor_faults);
    sc.spheres.push_back(std::move(setup));
  }
  return sc;
}

PlantScenario load_plant_scenario(const std::string& path) { return parse_plant_scenario(Node::load_file(path)); }

}  // namespace spheres::plant
