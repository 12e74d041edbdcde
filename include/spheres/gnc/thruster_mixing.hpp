// Thruster geometry → force/torque maps (Section 2.3). Everything is derived from the vehicle's
// thruster table; nothing is typed in from the printed matrices (the tests compare against them).
//
//   effectiveness E (6×12): thruster forces → body wrench [f; m] about a chosen centre of mass
//   pair effectiveness M⁻¹ (6×6): pair forces → [f; m/r] (Eq. 2.12/2.13 prototype, 2.22/2.23 flight)
//   mixing matrix M = (M⁻¹)⁻¹: [f; m/r] → pair forces (Eq. 2.14/2.15, 2.24/2.25)
#pragma once

#include <array>
#include <vector>

#include "spheres/math/types.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::gnc {

/// Column j: the body wrench [φ d_j; (p_j − c) × φ d_j] of thruster j+1 fully open, with
/// φ = `thrust` [N] and c = `center` (the centre of mass, body frame).
Effectiveness effectiveness(const VehicleModel& v, double thrust, const Vec3& center);

/// The moment arm r the reference assumes equal for all thrusters (8.0 cm prototype, 9.7 cm
/// flight): the largest component of p_j × d_j over all thrusters, about the body origin.
double moment_arm(const VehicleModel& v);

struct PairMixing {
  double moment_arm = 0.0;  ///< r [m]
  Mat6 pair_effectiveness;  ///< M⁻¹: pair forces → [f; m/r]
  Mat6 mixing;              ///< M: [f; m/r] → pair forces
};

/// M⁻¹ and M about `center`. With center = 0 they are the matrices the reference prints; with the
/// true centre of mass a commanded pure force produces no torque (Section 2.3.3).
PairMixing pair_mixing(const VehicleModel& v, const Vec3& center = Vec3::Zero());

/// Body wrench [f; m] → the six pair forces f_{a,b} (Eq. 2.15/2.25).
Vec6 pair_forces(const PairMixing& mixing, const Vec6& wrench);

/// Pair forces → the force each of the 12 thrusters must produce (≥ 0): a positive pair force is
/// the pair's first thruster, a negative one its second (Eqs. 2.6–2.11, 2.16–2.21).
ThrusterVector split_pairs(const VehicleModel& v, const Vec6& pair_forces);

/// Pure body-axis authority with every thruster at most fully open.
struct AxisAuthority {
  Vec3 max_force = Vec3::Zero();   ///< [N], largest pure force along +x, +y, +z
  Vec3 max_torque = Vec3::Zero();  ///< [N m], largest pure torque about +x, +y, +z
  /// Thrusters that fire (ids, ascending) for +f_x, −f_x, +f_y, −f_y, +f_z, −f_z (Tables 2.2/2.4).
  std::array<std::vector<int>, 6> force_thrusters;
  /// The same for +m_x, −m_x, +m_y, −m_y, +m_z, −m_z.
  std::array<std::vector<int>, 6> torque_thrusters;
};

/// For back-to-back pairs the pure-axis solution is unique: pair forces x = P⁻¹ (s e_k), scaled
/// until the busiest pair reaches φ. That is exact, not the reference's equal-arm approximation.
AxisAuthority axis_authority(const VehicleModel& v, double thrust, const Vec3& center = Vec3::Zero());

}  // namespace spheres::gnc
