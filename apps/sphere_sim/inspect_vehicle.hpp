#pragma once

#include <optional>
#include <string>

#include "spheres/math/types.hpp"

namespace spheres::app {

struct InspectVehicleOptions {
  std::string vehicle = "flight";     ///< name under config/vehicles or a path
  std::optional<double> thrust;       ///< overrides the vehicle's thrust per thruster [N]
  std::optional<Vec3> center_of_mass; ///< overrides the vehicle's centre of mass [m]
  bool json = false;
};

/// `sphere_sim inspect vehicle`: prints the thruster table, M⁻¹, M, the 6×12 effectiveness and the
/// pure-axis authority. Returns the process exit code; throws config::ConfigError on bad input.
int inspect_vehicle(const InspectVehicleOptions& options);

}  // namespace spheres::app
