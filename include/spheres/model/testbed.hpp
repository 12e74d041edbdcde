// The test bed a sphere flies in: the test volume, the five ultrasonic beacons of the PADS global
// element (Section 3.2.2), the speed of sound, and for the 1-g laboratory the air-carriage table.
// Loaded from config/testbeds/*.yaml. Flight code and plant share this geometry (beacon positions,
// volume); the file's plant-only sections — the ultrasound error model and the radio channels —
// are read by the plant (plant::parse_ultrasound_model in spheres/plant/hardware_model.hpp,
// plant::load_plant_testbed in spheres/plant/scenario.hpp).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "spheres/config/yaml_node.hpp"
#include "spheres/math/types.hpp"

namespace spheres {

enum class GravityMode { Zero, Lab };  ///< free-floating in the volume, or on the 1-g air table

struct Beacon {
  int id = 0;                          ///< 1..5
  Vec3 position = Vec3::Zero();        ///< t_j, global [m] (Eq. 3.21)
  Vec3 pointing = Vec3::UnitX();       ///< τ_j, unit transmitter normal, global (Eq. 3.25)
  double ping_delay = 0.0;             ///< [s] wait after the IR flash before its ping (Fig. 3-2)
  /// [s] how much later than its slot the pulse really leaves (electronics latency): a
  /// time of flight measured from the slot includes it, so PADS subtracts it before step 1's
  /// multiplication by the speed of sound. 0 for a layout nobody calibrated.
  double timing_offset = 0.0;
  /// 1σ² uncertainty of `position` [m²] from a calibration (sphere_calibrate writes it); all zero
  /// when the layout is taken as exact.
  Mat3 covariance = Mat3::Zero();
};

/// 1-g laboratory: spheres on air carriages glide on a glass table (planar x, y, yaw).
struct LabTable {
  double center_height = 0.0;   ///< z of the sphere centres above the volume's floor [m]
  double carriage_mass = 0.0;   ///< [kg] rides with the sphere
  double carriage_inertia_z = 0.0;  ///< [kg m²] added to the sphere's yaw inertia
  double friction = 0.0;        ///< residual Coulomb friction coefficient of the air bearing
  Eigen::Vector2d tilt = Eigen::Vector2d::Zero();  ///< table slope along x and y [rad]
};

struct Testbed {
  std::string name;
  std::string source;
  GravityMode gravity = GravityMode::Zero;
  Vec3 volume_min = Vec3::Zero();      ///< test volume corners, global [m]
  Vec3 volume_max = Vec3::Zero();
  double temperature = 20.0;           ///< [°C] air temperature (speed of sound)
  /// [m/s] a measured speed of sound (a calibration's `speed_of_sound:`); 0: from the temperature.
  double measured_speed_of_sound = 0.0;
  std::vector<Beacon> beacons;
  std::array<double, 3> sphere_ping_delays{};  ///< [s] ping slots of the spheres' own transmitters
  LabTable table;                      ///< used when gravity == Lab

  /// The measured speed of sound when the file gives one, else c = 331.3 √(1 + T/273.15) m/s
  /// (dry air).
  double speed_of_sound() const;
  bool inside(const Vec3& p, double margin = 0.0) const;
};

/// c = 331.3 √(1 + T/273.15) m/s, dry air at T °C.
double speed_of_sound_at(double temperature_c);

/// Reads a testbed document. `ultrasound` and `radio` are known keys that are not read here (the
/// plant's); they may be absent. `extra_keys` are further top-level keys a caller parses itself;
/// any other unknown key is an error.
Testbed parse_testbed(const config::Node& root, const std::vector<std::string>& extra_keys = {});
Testbed load_testbed(const std::string& path);

}  // namespace spheres
