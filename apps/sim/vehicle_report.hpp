// A vehicle's thruster geometry and what it gives (pair effectiveness M⁻¹ and mixing M of
// Hilstad 2002 Eqs. 2.12–2.14 / 2.22–2.24, the 6×12 effectiveness about the centre of mass, the
// pure-axis authority) as one JSON object: `sphere_sim inspect vehicle --json` prints it, the
// Python module's spheres.inspect_vehicle returns it.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "spheres/math/types.hpp"

namespace spheres::sim {

/// `vehicle` is a name under config/vehicles or a path; thrust [N] and centre of mass [m] override
/// the vehicle's. Throws config::ConfigError on a bad vehicle file.
nlohmann::json vehicle_report(const std::string& vehicle, std::optional<double> thrust = std::nullopt,
                              std::optional<Vec3> center_of_mass = std::nullopt);

/// x with |x| < 1e-12 written as 0 (no "-0" or 1e-17 noise in printed matrices).
inline double clean_zero(double x) { return x < 1e-12 && x > -1e-12 ? 0.0 : x; }

}  // namespace spheres::sim
