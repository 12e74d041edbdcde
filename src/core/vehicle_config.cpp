// Vehicle file loader: config/vehicles/*.yaml → VehicleModel, with full validation.
#include <algorithm>
#include <cmath>
#include <set>

#include <Eigen/Eigenvalues>

#include "spheres/config/documents.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres {
namespace {

using config::Node;
using config::Range;

constexpr double kGeomTol = 1e-6;  // [m] or unitless: tolerance of geometric consistency checks

// Physical floors, about three orders of magnitude below a SPHERES vehicle's figures (3.6 kg,
// 0.098 N per thruster, 0.17 kg of CO2, J ~ 0.02 kg m^2, a 0.873 rad/s gyro; reference Ch. 2):
// below them a value is a unit slip, and the dynamics divide by mass, inertia and thrust, so a
// zero or a denormal would fly as infinities.
constexpr double kMinMass = 1e-3;              // [kg]
constexpr double kMinThrust = 1e-4;            // [N]
constexpr double kMinPropellant = 1e-4;        // [kg]
constexpr double kMinSpecificImpulse = 1.0;    // [s]
constexpr double kMinPrincipalInertia = 1e-6;  // [kg m^2]
constexpr double kMinGyroRange = 1e-3;         // [rad/s]
constexpr double kMinSampleRate = 1.0;         // [Hz]

Mat3 read_inertia(const Node& n) {
  const Mat3 inertia = n.as_matrix(3, 3);
  if ((inertia - inertia.transpose()).cwiseAbs().maxCoeff() > 1e-12) n.fail("inertia matrix must be symmetric");
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(inertia);
  if (eig.eigenvalues().minCoeff() <= 0.0) n.fail("inertia matrix must be positive definite");
  if (eig.eigenvalues().minCoeff() < kMinPrincipalInertia)
    n.fail("the smallest principal moment of inertia is " + std::to_string(eig.eigenvalues().minCoeff()) +
           " kg m^2, below " + std::to_string(kMinPrincipalInertia) + " (a unit slip?)");
  const Vec3 p = eig.eigenvalues();  // principal moments must satisfy the triangle inequality
  if (p[0] + p[1] < p[2] * (1.0 - 1e-9)) n.fail("principal moments violate the triangle inequality");
  return inertia;
}

Mat3 parallel_axis(const Vec3& d) { return d.squaredNorm() * Mat3::Identity() - d * d.transpose(); }

// The CO₂ tank (2.1.1: "a tank containing liquid CO₂ propellant"; the reference gives no
// geometry, so the vehicle file states it and where its figures come from).
void read_tank(const Node& n, VehicleModel& v) {
  n.expect_keys({"center", "axis", "radius", "length"});
  PropellantTank& t = v.propellant.tank;
  t.center = n.at("center").as_vec3(Range::closed(-0.5, 0.5));
  t.axis = n.at("axis").as_unit_vec3();
  t.radius = n.at("radius").as_double(Range{0.0, 0.5, false, true});
  t.length = n.at("length").as_double(Range{0.0, 1.0, false, true});
  // The farthest point of the cylinder from the geometric centre must lie inside the shell.
  const double along = std::fabs(t.center.dot(t.axis)) + 0.5 * t.length;
  const double across = (t.center - t.center.dot(t.axis) * t.axis).norm() + t.radius;
  if (std::hypot(along, across) > 0.5 * v.shell_diameter + kGeomTol)
    n.fail("the tank does not fit inside the shell (farthest point " + std::to_string(std::hypot(along, across)) +
           " m from the centre, shell radius " + std::to_string(0.5 * v.shell_diameter) + " m)");
}

void read_thrusters(const Node& n, VehicleModel& v) {
  n.expect_keys({"thrust", "solenoid_delay", "rise_time", "table", "pairs"});
  v.thrust = n.at("thrust").as_double(Range::closed(kMinThrust, 10.0));
  v.solenoid_delay = n.at("solenoid_delay").as_double(Range::closed(0.0, 0.05));
  v.rise_time = n.at("rise_time").as_double(Range::closed(0.0, 0.01));

  const Node table = n.at("table");
  if (!table.is_sequence() || table.size() != kThrusterCount)
    table.fail("expected a list of " + std::to_string(kThrusterCount) + " thrusters");
  std::set<int> ids;
  for (const Node& t : table.elements()) {
    t.expect_keys({"id", "position", "direction"});
    Thruster th;
    const Node id = t.at("id");
    th.id = id.as_int(1, kThrusterCount);
    if (!ids.insert(th.id).second) id.fail("thruster " + std::to_string(th.id) + " is listed twice");
    th.position = t.at("position").as_vec3(Range::closed(-0.5, 0.5));
    th.direction = t.at("direction").as_unit_vec3();
    v.thrusters[static_cast<std::size_t>(th.id - 1)] = th;
  }

  const Node pairs = n.at("pairs");
  if (!pairs.is_sequence() || pairs.size() != kPairCount)
    pairs.fail("expected a list of " + std::to_string(kPairCount) + " thruster pairs");
  std::set<int> paired;
  for (std::size_t i = 0; i < kPairCount; ++i) {
    const Node p = pairs[i];
    if (!p.is_sequence() || p.size() != 2) p.fail("expected a pair [first, second] of thruster ids");
    ThrusterPair tp{p[0].as_int(1, kThrusterCount), p[1].as_int(1, kThrusterCount)};
    for (int id : {tp.positive, tp.negative})
      if (!paired.insert(id).second) p.fail("thruster " + std::to_string(id) + " is in more than one pair");
    // The pair model (f_pair = f_a − f_b) holds only for back-to-back thrusters: opposite forces on
    // one line of action, so the pair produces no torque of its own about any point.
    const Thruster& a = v.thruster(tp.positive);
    const Thruster& b = v.thruster(tp.negative);
    if ((a.direction + b.direction).norm() > kGeomTol)
      p.fail("thrusters " + std::to_string(a.id) + " and " + std::to_string(b.id) + " do not push in opposite directions");
    if ((b.position - a.position).cross(a.direction).norm() > kGeomTol)
      p.fail("thrusters " + std::to_string(a.id) + " and " + std::to_string(b.id) + " are not on one line of action");
    v.pairs[i] = tp;
  }
}

void read_receivers(const Node& n, VehicleModel& v) {
  n.expect_keys({"layout", "faces", "transmitter_face"});
  const Node layout = n.at("layout");
  if (!layout.is_sequence() || layout.size() < 3 || layout.size() > 4)
    layout.fail("expected 3 or 4 receiver positions [u, v] per face");
  std::vector<Eigen::Vector2d> uv;
  for (const Node& r : layout.elements()) uv.emplace_back(r.as_vector(2, Range::closed(-0.2, 0.2)));

  const Node faces = n.at("faces");
  if (!faces.is_sequence() || faces.size() != 6) faces.fail("expected a list of 6 receiver faces");
  for (const Node& f : faces.elements()) {
    f.expect_keys({"name", "center", "u", "v"});
    ReceiverFace face;
    face.name = f.at("name").as_string();
    for (const auto& other : v.faces)
      if (other.name == face.name) f.at("name").fail("face '" + face.name + "' is listed twice");
    face.center = f.at("center").as_vec3(Range::closed(-0.5, 0.5));
    const Vec3 u = f.at("u").as_unit_vec3();
    const Node v_node = f.at("v");
    const Vec3 vv = v_node.as_unit_vec3();
    if (std::fabs(u.dot(vv)) > kGeomTol) v_node.fail("u and v must be perpendicular");
    const Vec3 w = u.cross(vv);
    // p points away from the geometric centre of the sphere (Section 3.3.2).
    if (face.center.norm() < 1e-3 || w.dot(face.center.normalized()) < 1.0 - kGeomTol)
      v_node.fail("u × v must be the outward normal of the face (along its centre vector)");
    face.gamma.col(0) = u;
    face.gamma.col(1) = vv;
    face.gamma.col(2) = w;
    face.receivers_uv = uv;
    for (const auto& r : uv) face.receivers_body.push_back(face.center + r.x() * u + r.y() * vv);
    v.faces.push_back(face);
  }

  const Node tx = n.at("transmitter_face");
  const std::string tx_name = tx.as_string();
  v.transmitter_face = -1;
  for (std::size_t i = 0; i < v.faces.size(); ++i)
    if (v.faces[i].name == tx_name) v.transmitter_face = static_cast<int>(i);
  if (v.transmitter_face < 0) tx.fail("no receiver face is named '" + tx_name + "'");
}

InertialSensor read_sensor(const Node& n) {
  n.expect_keys({"axis", "position"});
  return InertialSensor{n.at("axis").as_unit_vec3(), n.at("position").as_vec3(Range::closed(-0.2, 0.2))};
}

void read_sensor_triad(const Node& n, std::array<InertialSensor, 3>& out) {
  if (!n.is_sequence() || n.size() != 3) n.fail("expected a list of 3 sensors (x, y, z)");
  for (std::size_t i = 0; i < 3; ++i) {
    out[i] = read_sensor(n[i]);
    if (std::fabs(out[i].axis.dot(Vec3::Unit(static_cast<Eigen::Index>(i)))) < 1.0 - kGeomTol)
      n[i].at("axis").fail("sensor " + std::to_string(i + 1) + " must be parallel to body axis " +
                           std::string(1, static_cast<char>('x' + i)) + " (Section 3.2.1)");
  }
}

void read_imu(const Node& n, VehicleModel& v) {
  n.expect_keys({"max_sample_rate", "gyro_range", "accelerometers", "gyros"});
  v.imu.max_sample_rate = n.at("max_sample_rate").as_double(Range::closed(kMinSampleRate, 1000.0));
  v.imu.gyro_range = n.at("gyro_range").as_double(Range::closed(kMinGyroRange, 50.0));
  read_sensor_triad(n.at("accelerometers"), v.imu.accelerometers);
  read_sensor_triad(n.at("gyros"), v.imu.gyros);
}

}  // namespace

Mat3 tank_inertia(const PropellantTank& tank, double m) {
  const double r2 = tank.radius * tank.radius, l2 = tank.length * tank.length;
  const Mat3 aa = tank.axis * tank.axis.transpose();
  return m * (0.5 * r2 * aa + (3.0 * r2 + l2) / 12.0 * (Mat3::Identity() - aa));
}

MassProperties mass_properties(const VehicleModel& v, double propellant) {
  const double full = v.propellant.initial_mass;
  const double m_p = std::clamp(propellant, 0.0, full);
  const PropellantTank& tank = v.propellant.tank;
  // The dry part: the full vehicle minus the full propellant cylinder (mass-weighted centre,
  // parallel-axis theorem about the full vehicle's centre of mass).
  const double m_dry = v.mass - full;
  const Vec3 c_dry = (v.mass * v.center_of_mass - full * tank.center) / m_dry;
  const Mat3 j_dry = v.inertia - tank_inertia(tank, full) - full * parallel_axis(tank.center - v.center_of_mass) -
                     m_dry * parallel_axis(c_dry - v.center_of_mass);
  // Put back what is left, at the tank's centroid.
  MassProperties out;
  out.mass = m_dry + m_p;
  out.center_of_mass = (m_dry * c_dry + m_p * tank.center) / out.mass;
  const Mat3 j = j_dry + m_dry * parallel_axis(c_dry - out.center_of_mass) + tank_inertia(tank, m_p) +
                 m_p * parallel_axis(tank.center - out.center_of_mass);
  // Exactly symmetric. Into another matrix: `J = 0.5 (J + Jᵀ)` in place reads entries it has
  // already written (Eigen checks that aliasing only in debug builds).
  out.inertia = 0.5 * (j + j.transpose());
  return out;
}

int VehicleModel::receiver_count() const {
  int n = 0;
  for (const auto& f : faces) n += static_cast<int>(f.receivers_body.size());
  return n;
}

VehicleModel parse_vehicle(const Node& root) {
  // `hardware_model` is the plant's (plant/hardware_model.hpp): a known key, not read here.
  root.expect_keys({"format", "name", "geometry", "mass", "inertia", "center_of_mass", "shell_diameter",
                    "propellant", "thrusters", "receivers", "imu", "hardware_model"});
  const Node format = root.at("format");
  if (format.as_string() != "spheres-vehicle/1")
    format.fail("unsupported format '" + format.as_string() + "' (expected spheres-vehicle/1)");

  VehicleModel v;
  v.source = root.file();
  v.name = root.at("name").as_string();
  v.geometry = root.at("geometry").as_enum({"flight", "prototype", "custom"});
  v.mass = root.at("mass").as_double(Range::closed(kMinMass, 100.0));
  v.inertia = read_inertia(root.at("inertia"));
  v.center_of_mass = root.at("center_of_mass").as_vec3(Range::closed(-kCenterOfMassLimit, kCenterOfMassLimit));
  v.shell_diameter = root.at("shell_diameter").as_double(Range{0.0, 2.0, false, true});

  const Node prop = root.at("propellant");
  prop.expect_keys({"initial_mass", "specific_impulse", "tank"});
  v.propellant.initial_mass = prop.at("initial_mass").as_double(Range{kMinPropellant, 1e300, true, true});
  if (v.propellant.initial_mass >= v.mass) prop.at("initial_mass").fail("propellant must weigh less than the wet mass");
  v.propellant.specific_impulse = prop.at("specific_impulse").as_double(Range::closed(kMinSpecificImpulse, 1000.0));
  read_tank(prop.at("tank"), v);
  {  // the dry vehicle (full minus the propellant cylinder) must still be a rigid body
    const Mat3 dry = mass_properties(v, 0.0).inertia;
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(dry);
    const Vec3 p = eig.eigenvalues();
    if (p[0] <= 0.0 || p[0] + p[1] < p[2] * (1.0 - 1e-9))
      prop.at("tank").fail("the full tank's inertia exceeds the vehicle's: the empty vehicle's inertia would not be physical");
  }

  read_thrusters(root.at("thrusters"), v);
  read_receivers(root.at("receivers"), v);
  read_imu(root.at("imu"), v);
  return v;
}

VehicleModel load_vehicle(const std::string& path, config::Documents* docs) {
  return parse_vehicle(config::load_document(path, docs));
}

}  // namespace spheres
