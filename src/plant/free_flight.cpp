#include "spheres/plant/free_flight.hpp"

#include <cmath>

namespace spheres::plant {
namespace {

// The state's rates, written out (this runs four times per body per millisecond): q̇ = ½ q ⊗ (0, ω)
// with q = (w, x, y, z) body → global, and ω̇ = J⁻¹ (Rᵀ T − ω × J ω).
struct Rates {
  double qw, qx, qy, qz;  // q̇
  Vec3 omega_dot;
};

Rates derivative(const double (&q)[4], const Vec3& w, const Mat3& J, const Mat3& J_inv, const Vec3& torque_global,
                 bool torqued) {
  Rates r;
  r.qw = 0.5 * (-q[1] * w.x() - q[2] * w.y() - q[3] * w.z());
  r.qx = 0.5 * (q[0] * w.x() + q[2] * w.z() - q[3] * w.y());
  r.qy = 0.5 * (q[0] * w.y() + q[3] * w.x() - q[1] * w.z());
  r.qz = 0.5 * (q[0] * w.z() + q[1] * w.y() - q[2] * w.x());
  Vec3 torque_body = Vec3::Zero();
  if (torqued) {
    // Rᵀ T: T turned by the conjugate of the unit quaternion (s, v) (normalised here: the RK4
    // stages are not quite unit), T + 2 s (T × v) + 2 v × (v × T) = T + s t − v × t, t = 2 T × v.
    const double n = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const Vec3 v(q[1] * n, q[2] * n, q[3] * n);
    const Vec3 t = 2.0 * torque_global.cross(v);
    torque_body = torque_global + (q[0] * n) * t - v.cross(t);
  }
  r.omega_dot = J_inv * (torque_body - w.cross(J * w));
  return r;
}

}  // namespace

void free_flight_step(FreeBody& b, double mass, const Mat3& J, const Mat3& J_inv, const Vec3& force,
                      const Vec3& torque_global, double dt) {
  const Vec3 a = force / mass;
  b.position += b.velocity * dt + 0.5 * a * dt * dt;
  b.velocity += a * dt;

  const bool torqued = torque_global.x() != 0.0 || torque_global.y() != 0.0 || torque_global.z() != 0.0;
  const double q0[4] = {b.q.w(), b.q.x(), b.q.y(), b.q.z()};
  const Vec3 w0 = b.omega_body;
  auto stage = [&](const Rates& k, double h, double (&q)[4]) {
    q[0] = q0[0] + h * k.qw;
    q[1] = q0[1] + h * k.qx;
    q[2] = q0[2] + h * k.qy;
    q[3] = q0[3] + h * k.qz;
    return Vec3(w0 + h * k.omega_dot);
  };
  double q[4];
  const Rates k1 = derivative(q0, w0, J, J_inv, torque_global, torqued);
  const Vec3 w2 = stage(k1, 0.5 * dt, q);
  const Rates k2 = derivative(q, w2, J, J_inv, torque_global, torqued);
  const Vec3 w3 = stage(k2, 0.5 * dt, q);
  const Rates k3 = derivative(q, w3, J, J_inv, torque_global, torqued);
  const Vec3 w4 = stage(k3, dt, q);
  const Rates k4 = derivative(q, w4, J, J_inv, torque_global, torqued);
  const double c = dt / 6.0;
  const Eigen::Quaterniond q1(q0[0] + c * (k1.qw + 2.0 * k2.qw + 2.0 * k3.qw + k4.qw),
                              q0[1] + c * (k1.qx + 2.0 * k2.qx + 2.0 * k3.qx + k4.qx),
                              q0[2] + c * (k1.qy + 2.0 * k2.qy + 2.0 * k3.qy + k4.qy),
                              q0[3] + c * (k1.qz + 2.0 * k2.qz + 2.0 * k3.qz + k4.qz));
  b.omega_body = w0 + c * (k1.omega_dot + 2.0 * k2.omega_dot + 2.0 * k3.omega_dot + k4.omega_dot);
  b.q = q1.normalized();
}

}  // namespace spheres::plant
