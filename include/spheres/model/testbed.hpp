// The test bed a sphere flies in: the test volume, the five ultrasonic beacons of the PADS global
// element (Section 3.2.2), the speed of sound, and for the 1-g laboratory the air-carriage table.
// Loaded from config/testbeds/*.yaml. Flight code uses the geometry (beacon positions, volume);
// the plant also uses the ultrasound error model.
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
};

/// 1-g laboratory: spheres on air carriages glide on a glass table (planar x, y, yaw).
struct LabTable {
  double center_height = 0.0;   ///< z of the sphere centres above the volume's floor [m]
  double carriage_mass = 0.0;   ///< [kg] rides with the sphere
  double carriage_inertia_z = 0.0;  ///< [kg m²] added to the sphere's yaw inertia
  double friction = 0.0;        ///< residual Coulomb friction coefficient of the air bearing
  Eigen::Vector2d tilt = Eigen::Vector2d::Zero();  ///< table slope along x and y [rad]
};

/// How the ultrasound ranging deviates from geometry (Section 3.3.2). Plant only.
struct UltrasoundModel {
  double range_noise = 0.0;            ///< [m] 1σ white noise per reception
  double bias_receiver_60deg = 0.0;    ///< [m] range bias at receiver angle φ = 60°, ∝ (1 − cos φ)
  double bias_transmitter_45deg = 0.0; ///< [m] range bias at transmitter angle ψ = 45°, ∝ (1 − cos ψ)
  double bias_per_meter = 0.0;         ///< [m/m] range-proportional bias
  double echo_rate = 0.0;              ///< fraction of receptions replaced by a late echo
  double echo_extra_min = 0.0;         ///< [m] extra path of an echo, uniform in [min, max]
  double echo_extra_max = 0.0;
  double receiver_cone = 0.0;          ///< [rad] receivers hear nothing beyond this angle φ
  double transmitter_cone = 0.0;       ///< [rad] transmitters reach nothing beyond this angle ψ
};

struct Testbed {
  std::string name;
  std::string source;
  GravityMode gravity = GravityMode::Zero;
  Vec3 volume_min = Vec3::Zero();      ///< test volume corners, global [m]
  Vec3 volume_max = Vec3::Zero();
  double temperature = 20.0;           ///< [°C] air temperature (speed of sound)
  std::vector<Beacon> beacons;
  std::array<double, 3> sphere_ping_delays{};  ///< [s] ping slots of the spheres' own transmitters
  LabTable table;                      ///< used when gravity == Lab
  UltrasoundModel ultrasound;

  /// c = 331.3 √(1 + T/273.15) m/s, dry air.
  double speed_of_sound() const;
  bool inside(const Vec3& p, double margin = 0.0) const;
};

/// Reads a testbed document. `extra_keys` are top-level keys a caller parses itself (the plant
/// reads `radio`); any other unknown key is an error.
Testbed parse_testbed(const config::Node& root, const std::vector<std::string>& extra_keys = {"radio"});
Testbed load_testbed(const std::string& path);

}  // namespace spheres
