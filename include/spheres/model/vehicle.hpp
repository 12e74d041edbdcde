// The vehicle model: everything about one sphere's hardware that the flight software and the
// plant both need (geometry of thrusters, receivers and inertial sensors, mass properties).
// Loaded from config/vehicles/*.yaml; the fields are SI (docs/DESIGN.md §1). How one real unit
// deviates from it (thrust scatter, valve fall time, IMU rate, noise and biases: the file's
// `hardware_model:` section) is the plant's alone: plant::HardwareModel, spheres/plant/hardware_model.hpp.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "spheres/math/constants.hpp"
#include "spheres/math/types.hpp"

namespace spheres {

namespace config {
class Node;
class Documents;
}  // namespace config

/// One cold-gas thruster (Tables 2.1 and 2.3, converted from cm to m).
struct Thruster {
  int id = 0;                  ///< 1..12
  Vec3 position = Vec3::Zero();   ///< nozzle position in the body frame [m]
  Vec3 direction = Vec3::Zero();  ///< unit direction of the force it exerts on the sphere (body)
};

/// Two back-to-back thrusters on one line of action: the pair force f_{a,b} = f_a − f_b
/// (Eqs. 2.6–2.11 prototype, 2.16–2.21 flight). Positive means thruster `positive` fires.
struct ThrusterPair {
  int positive = 0;  ///< thruster id
  int negative = 0;  ///< thruster id
};

/// One receiver face (the "sensor plane" of Section 3.3.2, Fig. 3-4).
struct ReceiverFace {
  std::string name;                 ///< e.g. "+x"
  Vec3 center = Vec3::Zero();       ///< s_i: body origin → centre of the face [m] (Eq. 3.21)
  Mat3 gamma = Mat3::Identity();    ///< Γ_i: sensor (u, v, w) frame → body; w = p_i, the outward normal
  std::vector<Eigen::Vector2d> receivers_uv;  ///< receiver positions in the face plane, from its centre [m]
  std::vector<Vec3> receivers_body;           ///< the same receivers in the body frame [m]
  Vec3 normal() const { return gamma.col(2); }
};

/// A single-axis inertial sensor (Section 3.2.1): sensitive axis and mounting point, body frame.
struct InertialSensor {
  Vec3 axis = Vec3::UnitX();
  Vec3 position = Vec3::Zero();
};

struct ImuMounting {
  double max_sample_rate = 100.0;                 ///< [Hz] (docs/DESIGN.md §1: IMU up to 100 Hz)
  double gyro_range = 50.0 * kRadPerDeg;  ///< [rad/s] saturation, ±50°/s
  std::array<InertialSensor, 3> accelerometers;   ///< off-centre, parallel to the body axes
  std::array<InertialSensor, 3> gyros;            ///< aligned with the body axes
};

/// The volume the propellant fills: a circular cylinder (the CO₂ tank of 2.1.1). The propellant is
/// taken to fill it with uniform density, so its centre stays at `center` as it is used and its own
/// inertia shrinks in proportion to its mass (liquid–vapour separation and slosh are not modelled).
struct PropellantTank {
  Vec3 center = Vec3::Zero();   ///< centroid, body frame from the geometric centre [m]
  Vec3 axis = Vec3::UnitZ();    ///< unit axis, body frame
  double radius = 0.0;          ///< inner radius [m]
  double length = 0.0;          ///< inner length along the axis [m]
};

struct Propellant {
  double initial_mass = 0.0;       ///< CO₂ in a full tank [kg]
  double specific_impulse = 0.0;   ///< [s]; mass flow per open thruster = thrust / (Isp g0)
  PropellantTank tank;
};

/// Mass, centre of mass (body frame, from the geometric centre) and inertia (about that centre of
/// mass, body axes) of a sphere.
struct MassProperties {
  double mass = 0.0;
  Vec3 center_of_mass = Vec3::Zero();
  Mat3 inertia = Mat3::Identity();
};

/// The largest |component| of a centre of mass a vehicle file (and `inspect vehicle --com`)
/// accepts [m]: 0.1 m is half the flight vehicle's shell radius, past any ballast configuration.
constexpr double kCenterOfMassLimit = 0.1;

struct VehicleModel {
  std::string name;        ///< e.g. "flight"
  std::string geometry;    ///< "flight" or "prototype" (which mixing matrix the reference prints)
  std::string source;      ///< the file it was loaded from
  double mass = 0.0;                        ///< wet mass [kg] (full tank)
  Mat3 inertia = Mat3::Identity();          ///< about the centre of mass, body axes [kg m²] (full tank)
  Vec3 center_of_mass = Vec3::Zero();       ///< body frame [m] (full tank)
  double shell_diameter = 0.0;              ///< [m]
  double thrust = 0.0;                      ///< nominal steady-state thrust φ per thruster [N]
  double solenoid_delay = 0.0;              ///< τ [s] (Section 2.2)
  double rise_time = 0.0;                   ///< force rise after the delay [s] (< 1 ms)
  std::array<Thruster, kThrusterCount> thrusters;  ///< index = id − 1
  std::array<ThrusterPair, kPairCount> pairs;
  std::vector<ReceiverFace> faces;
  int transmitter_face = 0;                 ///< index into faces of the inter-sphere transmitter
  ImuMounting imu;
  Propellant propellant;

  const Thruster& thruster(int id) const { return thrusters.at(static_cast<std::size_t>(id - 1)); }
  int receiver_count() const;
};

/// Inertia of the propellant (uniform solid cylinder of mass m) about its own centroid, body axes:
/// m r²/2 along the axis, m (3r² + L²)/12 across it.
Mat3 tank_inertia(const PropellantTank& tank, double m);

/// Mass properties with `propellant` kg left in the tank (0 ≤ propellant ≤ initial_mass). The
/// vehicle's mass, centre of mass and inertia are those of the full tank; the dry part is what
/// remains when the full propellant cylinder is taken out (parallel-axis theorem), and the
/// propellant left is put back at the tank's centroid:
///   m = m_dry + m_p,  c = (m_dry c_dry + m_p c_tank)/m,
///   J = J_dry + m_dry S(c_dry − c) + J_tank(m_p) + m_p S(c_tank − c),  S(d) = (dᵀd) I − d dᵀ.
MassProperties mass_properties(const VehicleModel& v, double propellant);

/// Reads and validates a vehicle document. Throws config::ConfigError naming file, line, column and
/// key path for any problem (wrong type, missing or unknown key, value out of range, bad shape,
/// inconsistent geometry). `hardware_model` is a known key that is not read here (the plant's:
/// plant::parse_hardware_model); it may be absent.
VehicleModel parse_vehicle(const config::Node& root);
/// parse_vehicle of a file (from `docs`, when given: parsed once per run, config/documents.hpp).
VehicleModel load_vehicle(const std::string& path, config::Documents* docs = nullptr);

}  // namespace spheres
