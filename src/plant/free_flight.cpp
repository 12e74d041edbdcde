#include "spheres/plant/free_flight.hpp"

namespace spheres::plant {
namespace {

struct Rates {
  Eigen::Vector4d q_dot;  // (w, x, y, z)
  Vec3 omega_dot;
};

Eigen::Quaterniond from_coeffs(const Eigen::Vector4d& c) { return Eigen::Quaterniond(c[0], c[1], c[2], c[3]); }
Eigen::Vector4d coeffs(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

Rates derivative(const Eigen::Vector4d& qc, const Vec3& w, const Mat3& J, const Mat3& J_inv, const Vec3& torque_global) {
  const Eigen::Quaterniond q = from_coeffs(qc);
  const Eigen::Quaterniond qd = q * Eigen::Quaterniond(0.0, w.x(), w.y(), w.z());
  Rates r;
  r.q_dot = 0.5 * coeffs(qd);
  // The torque in body axes at this attitude (q is body → global: body = q⁻¹ · global).
  const Vec3 torque_body = q.conjugate() * torque_global;
  r.omega_dot = J_inv * (torque_body - w.cross(J * w));
  return r;
}

}  // namespace

void free_flight_step(FreeBody& b, double mass, const Mat3& J, const Mat3& J_inv, const Vec3& force,
                      const Vec3& torque_global, double dt) {
  const Vec3 a = force / mass;
  b.position += b.velocity * dt + 0.5 * a * dt * dt;
  b.velocity += a * dt;

  const Eigen::Vector4d q0 = coeffs(b.q);
  const Vec3 w0 = b.omega_body;
  const Rates k1 = derivative(q0, w0, J, J_inv, torque_global);
  const Rates k2 = derivative(q0 + 0.5 * dt * k1.q_dot, w0 + 0.5 * dt * k1.omega_dot, J, J_inv, torque_global);
  const Rates k3 = derivative(q0 + 0.5 * dt * k2.q_dot, w0 + 0.5 * dt * k2.omega_dot, J, J_inv, torque_global);
  const Rates k4 = derivative(q0 + dt * k3.q_dot, w0 + dt * k3.omega_dot, J, J_inv, torque_global);
  const Eigen::Vector4d q1 = q0 + dt / 6.0 * (k1.q_dot + 2.0 * k2.q_dot + 2.0 * k3.q_dot + k4.q_dot);
  b.omega_body = w0 + dt / 6.0 * (k1.omega_dot + 2.0 * k2.omega_dot + 2.0 * k3.omega_dot + k4.omega_dot);
  b.q = from_coeffs(q1).normalized();
}

}  // namespace spheres::plant
