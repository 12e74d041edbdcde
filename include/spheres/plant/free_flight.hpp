// Free flight of one rigid body over one plant step, outside ODE: what the world does for a body
// that touches nothing in the zero-g volume (world.cpp hands a body to ODE only for the steps it
// may be in contact, and on the lab table, whose Plane2D joint and friction are ODE's).
//
// free_flight_step: the force F and the torque T about the centre of mass are the step's, constant
// in the global frame (as ODE applies its accumulators: what a body just taken from ODE still has).
// powered_flight_step (below): the thrusters' wrench, constant in the body frame. The centre of mass moves exactly under a constant force:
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

/// Advances `b` by dt under a force and a torque fixed in the BODY frame (`accel_body` = F/m, the
/// centre of mass's acceleration in body axes; `torque_body` about the centre of mass): the
/// thrusters' wrench, which turns with the body. Euler's equations as above with J ω̇ = T − ω × J ω,
/// and the centre of mass's v̇ = R(q) a, ṗ = v, all in one fourth-order Runge–Kutta step (the
/// rotation of each stage normalised), q normalised after it. For a body that does not turn
/// (or turns about the force's line) the translation is exact: p⁺ = p + v dt + ½ R a dt².
void powered_flight_step(FreeBody& b, const Mat3& inertia, const Mat3& inertia_inv, const Vec3& accel_body,
                         const Vec3& torque_body, double dt);
/// The rates of a body's rotation: q̇ (w, x, y, z, as FreeBody::q) and ω̇ (body), and the centre of
/// mass's acceleration in the global frame (zero with no force).
struct FreeRates {
  double q_dot[4] = {0.0, 0.0, 0.0, 0.0};
  Vec3 omega_dot = Vec3::Zero();
  Vec3 accel_global = Vec3::Zero();
};
FreeRates torque_free_rates(const FreeBody& b, const Mat3& inertia, const Mat3& inertia_inv);
/// The same under a body-frame wrench (powered_flight_step's).
FreeRates powered_rates(const FreeBody& b, const Mat3& inertia, const Mat3& inertia_inv, const Vec3& accel_body,
                        const Vec3& torque_body);

/// A quiet span: free flight with no force and no torque from `start` over `length` seconds, its
/// end integrated (free_flight_step in one step) and the rates at both ends known. The states in
/// between are read from it, not integrated: the centre of mass moves exactly (v constant), the
/// attitude and the rate follow the cubic Hermite interpolant of the two ends and their rates
/// (error ~ (|ω| H)⁴ |ω| H / 384, 1e-14 at H = 5 ms and 0.3 rad/s). The IMU's integrals over it
/// are those of the same interpolant: ∫ω dt is exact for a cubic (Hermite's end correction), ∫ωωᵀ dt
/// by three-point Gauss–Legendre (exact to degree 5; the product is of degree 6).
///
/// A *powered* span (`powered`) flies a constant body-frame wrench instead (a thruster pulse's
/// steady part): its end by powered_flight_step in one step, the rates at both ends with the
/// torque, and the centre of mass between them by the cubic Hermite interpolants of position
/// (p, v at the ends) and velocity (v, R a at the ends) — exact while the body does not turn.
struct QuietSpan {
  FreeBody start, end;
  FreeRates start_rates, end_rates;
  double length = 0.0;  ///< [s]
  bool powered = false;
  Vec3 force_body = Vec3::Zero(), torque_body = Vec3::Zero();  ///< the wrench (powered): body frame, about the CoM
  Vec3 accel_body = Vec3::Zero();                              ///< force_body / mass
  /// Integrates the end from `start` and `start_rates` (which the caller provides: often they are
  /// the previous span's end rates).
  void fly(const Mat3& inertia, const Mat3& inertia_inv, double seconds);
  /// The state at start + tau·length, 0 ≤ tau ≤ 1.
  FreeBody at(double tau) const;
  Vec3 rate_at(double tau) const;
  Vec3 position_at(double tau) const;  ///< the centre of mass [m]
  Vec3 velocity_at(double tau) const;  ///< of the centre of mass [m/s]
  Vec3 rate_integral() const;        ///< ∫ω dt over the span (body) [rad]
  Mat3 rate_outer_integral() const;  ///< ∫ωωᵀ dt over the span [rad²/s]
};

}  // namespace spheres::plant
