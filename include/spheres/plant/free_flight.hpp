// Free flight of one rigid body over one plant step, outside ODE: what the world does for a body
// that touches nothing in the zero-g volume (world.cpp hands a body to ODE only for the steps it
// may be in contact, and on the lab table, whose Plane2D joint and friction are ODE's).
//
// The force F and the torque T about the centre of mass are the step's, constant in the global
// frame (as ODE applies its accumulators). The centre of mass moves exactly under a constant force:
// v⁺ = v + F/m·dt, p⁺ = p + v·dt + ½F/m·dt². The rotation follows Euler's equations in the body
// frame, J ω̇ = Rᵀ T − ω × J ω (Eqs. 3.44–3.47), and q̇ = ½ q ⊗ (0, ω) (Eq. 3.50, in the Hamilton
// body → global form ODE stores), integrated with the classical fourth-order Runge–Kutta method
// over the step and normalised after it. At the test bed's rates (|ω| dt ≤ 3e-3 at 1 ms) its error
// is ~(|ω| dt)⁵ per step: a 20 s tumble at 0.3 rad/s stays within 1e-13 rad of the exact motion,
// where ODE's first-order step with its gyroscopic term was 1.8e-5 rad off.
#pragma once

#include <Eigen/Geometry>

#include "spheres/math/types.hpp"

namespace spheres::plant {

struct FreeBody {
  Vec3 position = Vec3::Zero();   ///< centre of mass, global [m]
  Vec3 velocity = Vec3::Zero();   ///< centre of mass, global [m/s]
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< body → global (Hamilton, as ODE's)
  Vec3 omega_body = Vec3::Zero(); ///< body frame [rad/s]
};

/// Advances `b` by dt under the force and torque (global frame, about the centre of mass).
void free_flight_step(FreeBody& b, double mass, const Mat3& inertia, const Mat3& inertia_inv, const Vec3& force,
                      const Vec3& torque_global, double dt);

}  // namespace spheres::plant
