// The sphere state vector of B.1 / Eq. 3.43: x = [r v q ω], 13 entries. Position and velocity in
// the global frame, rate in the body frame, attitude scalar last (Θ(q): global → body).
// Shared by estimation (PADS writes it), gnc (the SCI modules read it) and the executive.
#pragma once

#include <array>

#include "spheres/math/quaternion.hpp"

namespace spheres {

/// Indices into the 13-entry array form (Table B.1).
enum StateIndex : int {
  POS_X = 0, POS_Y, POS_Z, VEL_X, VEL_Y, VEL_Z, QUAT_1, QUAT_2, QUAT_3, QUAT_4, RATE_X, RATE_Y, RATE_Z,
  kStateSize
};
/// Indices into the control array (Table B.2): force global frame, torque body frame.
enum ControlIndex : int { FORCE_X = 0, FORCE_Y, FORCE_Z, TORQUE_X, TORQUE_Y, TORQUE_Z, kControlSize };

struct State {
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Quaternion attitude;
  Vec3 rate = Vec3::Zero();

  std::array<double, kStateSize> to_array() const {
    return {position.x(), position.y(), position.z(), velocity.x(), velocity.y(), velocity.z(),
            attitude.q1(), attitude.q2(), attitude.q3(), attitude.q4(), rate.x(), rate.y(), rate.z()};
  }
  static State from_array(const std::array<double, kStateSize>& a) {
    State s;
    s.position = Vec3(a[POS_X], a[POS_Y], a[POS_Z]);
    s.velocity = Vec3(a[VEL_X], a[VEL_Y], a[VEL_Z]);
    s.attitude = Quaternion(a[QUAT_1], a[QUAT_2], a[QUAT_3], a[QUAT_4]);
    s.rate = Vec3(a[RATE_X], a[RATE_Y], a[RATE_Z]);
    return s;
  }
};

}  // namespace spheres
