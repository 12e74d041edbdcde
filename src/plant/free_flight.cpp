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

// The rotation's rates under a torque in body axes (the thrusters' wrench, powered_flight_step).
Rates body_derivative(const double (&q)[4], const Vec3& w, const Mat3& J, const Mat3& J_inv, const Vec3& torque_body) {
  Rates r;
  r.qw = 0.5 * (-q[1] * w.x() - q[2] * w.y() - q[3] * w.z());
  r.qx = 0.5 * (q[0] * w.x() + q[2] * w.z() - q[3] * w.y());
  r.qy = 0.5 * (q[0] * w.y() + q[3] * w.x() - q[1] * w.z());
  r.qz = 0.5 * (q[0] * w.z() + q[1] * w.y() - q[2] * w.x());
  r.omega_dot = J_inv * (torque_body - w.cross(J * w));
  return r;
}

// R(q) a for q = (w, x, y, z) body → global, normalised here (an RK4 stage is not quite unit):
// with (s, v) = q / |q|, R a = a + 2 s (v × a) + 2 v × (v × a) = a + s t + v × t, t = 2 v × a.
Vec3 to_global(const double (&q)[4], const Vec3& a) {
  const double n = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const Vec3 v(q[1] * n, q[2] * n, q[3] * n);
  const Vec3 t = 2.0 * v.cross(a);
  return a + (q[0] * n) * t + v.cross(t);
}

Rates derivative(const double (&q)[4], const Vec3& w, const Mat3& J, const Mat3& J_inv, const Vec3& torque_global,
                 bool torqued) {
  Vec3 torque_body = Vec3::Zero();
  if (torqued) {
    // Rᵀ T: T turned by the conjugate of the unit quaternion (s, v) (normalised here: the RK4
    // stages are not quite unit), T + 2 s (T × v) + 2 v × (v × T) = T + s t − v × t, t = 2 T × v.
    const double n = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const Vec3 v(q[1] * n, q[2] * n, q[3] * n);
    const Vec3 t = 2.0 * torque_global.cross(v);
    torque_body = torque_global + (q[0] * n) * t - v.cross(t);
  }
  return body_derivative(q, w, J, J_inv, torque_body);
}

// The step's end from its four stages: q (normalised) and ω by the RK4 weights.
void finish_rotation(FreeBody& b, const double (&q0)[4], const Vec3& w0, const Rates& k1, const Rates& k2, const Rates& k3,
                     const Rates& k4, double c) {
  const Eigen::Quaterniond q1(q0[0] + c * (k1.qw + 2.0 * k2.qw + 2.0 * k3.qw + k4.qw),
                              q0[1] + c * (k1.qx + 2.0 * k2.qx + 2.0 * k3.qx + k4.qx),
                              q0[2] + c * (k1.qy + 2.0 * k2.qy + 2.0 * k3.qy + k4.qy),
                              q0[3] + c * (k1.qz + 2.0 * k2.qz + 2.0 * k3.qz + k4.qz));
  b.omega_body = w0 + c * (k1.omega_dot + 2.0 * k2.omega_dot + 2.0 * k3.omega_dot + k4.omega_dot);
  b.q = q1.normalized();
}

FreeRates free_rates(const Rates& r) {
  FreeRates out;
  out.q_dot[0] = r.qw;
  out.q_dot[1] = r.qx;
  out.q_dot[2] = r.qy;
  out.q_dot[3] = r.qz;
  out.omega_dot = r.omega_dot;
  return out;
}

Rates rates_of(const FreeRates& r) {
  Rates k;
  k.qw = r.q_dot[0];
  k.qx = r.q_dot[1];
  k.qy = r.q_dot[2];
  k.qz = r.q_dot[3];
  k.omega_dot = r.omega_dot;
  return k;
}

// The centre of mass under a constant force: exact.
void translate(FreeBody& b, const Vec3& a, double dt) {
  b.position += b.velocity * dt + 0.5 * a * dt * dt;
  b.velocity += a * dt;
}

// The rotation's RK4 step under a global torque, from its first stage k1 (the rates at the start:
// a span has them already).
void rotate(FreeBody& b, const Mat3& J, const Mat3& J_inv, const Vec3& torque_global, bool torqued, double dt,
            const Rates& k1) {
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
  const Vec3 w2 = stage(k1, 0.5 * dt, q);
  const Rates k2 = derivative(q, w2, J, J_inv, torque_global, torqued);
  const Vec3 w3 = stage(k2, 0.5 * dt, q);
  const Rates k3 = derivative(q, w3, J, J_inv, torque_global, torqued);
  const Vec3 w4 = stage(k3, dt, q);
  const Rates k4 = derivative(q, w4, J, J_inv, torque_global, torqued);
  finish_rotation(b, q0, w0, k1, k2, k3, k4, dt / 6.0);
}

// The powered RK4 step from its first stage: k1 the rotation's rates, a1 the acceleration R(q) a.
void fly_powered(FreeBody& b, const Mat3& J, const Mat3& J_inv, const Vec3& accel_body, const Vec3& torque_body,
                 double dt, const Rates& k1, const Vec3& a1) {
  const double q0[4] = {b.q.w(), b.q.x(), b.q.y(), b.q.z()};
  const Vec3 w0 = b.omega_body, v0 = b.velocity;
  // Stage k: the rotation's rates, the centre of mass's acceleration R(q) a and its velocity.
  double q[4];
  auto stage = [&](const Rates& k, const Vec3& a, double h, Vec3& w, Vec3& v) {
    q[0] = q0[0] + h * k.qw;
    q[1] = q0[1] + h * k.qx;
    q[2] = q0[2] + h * k.qy;
    q[3] = q0[3] + h * k.qz;
    w = w0 + h * k.omega_dot;
    v = v0 + h * a;
  };
  Vec3 w2, w3, w4, v2, v3, v4;
  stage(k1, a1, 0.5 * dt, w2, v2);
  const Rates k2 = body_derivative(q, w2, J, J_inv, torque_body);
  const Vec3 a2 = to_global(q, accel_body);
  stage(k2, a2, 0.5 * dt, w3, v3);
  const Rates k3 = body_derivative(q, w3, J, J_inv, torque_body);
  const Vec3 a3 = to_global(q, accel_body);
  stage(k3, a3, dt, w4, v4);
  const Rates k4 = body_derivative(q, w4, J, J_inv, torque_body);
  const Vec3 a4 = to_global(q, accel_body);
  const double c = dt / 6.0;
  b.position += c * (v0 + 2.0 * v2 + 2.0 * v3 + v4);
  b.velocity = v0 + c * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
  finish_rotation(b, q0, w0, k1, k2, k3, k4, c);
}

}  // namespace

void free_flight_step(FreeBody& b, double mass, const Mat3& J, const Mat3& J_inv, const Vec3& force,
                      const Vec3& torque_global, double dt) {
  translate(b, force / mass, dt);
  const bool torqued = torque_global.x() != 0.0 || torque_global.y() != 0.0 || torque_global.z() != 0.0;
  const double q0[4] = {b.q.w(), b.q.x(), b.q.y(), b.q.z()};
  rotate(b, J, J_inv, torque_global, torqued, dt, derivative(q0, b.omega_body, J, J_inv, torque_global, torqued));
}

void powered_flight_step(FreeBody& b, const Mat3& J, const Mat3& J_inv, const Vec3& accel_body, const Vec3& torque_body,
                         double dt) {
  const double q0[4] = {b.q.w(), b.q.x(), b.q.y(), b.q.z()};
  fly_powered(b, J, J_inv, accel_body, torque_body, dt, body_derivative(q0, b.omega_body, J, J_inv, torque_body),
              to_global(q0, accel_body));
}

FreeRates powered_rates(const FreeBody& b, const Mat3& J, const Mat3& J_inv, const Vec3& accel_body,
                        const Vec3& torque_body) {
  const double q[4] = {b.q.w(), b.q.x(), b.q.y(), b.q.z()};
  FreeRates out = free_rates(body_derivative(q, b.omega_body, J, J_inv, torque_body));
  out.accel_global = to_global(q, accel_body);
  return out;
}

FreeRates torque_free_rates(const FreeBody& b, const Mat3& J, const Mat3& J_inv) {
  const double q[4] = {b.q.w(), b.q.x(), b.q.y(), b.q.z()};
  return free_rates(derivative(q, b.omega_body, J, J_inv, Vec3::Zero(), false));
}

namespace {

// Cubic Hermite basis on [0, 1]: y(τ) = h00 y0 + h10 H y0' + h01 y1 + h11 H y1'.
struct Hermite {
  double h00, h10, h01, h11;
  explicit Hermite(double t)
      : h00((2.0 * t - 3.0) * t * t + 1.0),
        h10(((t - 2.0) * t + 1.0) * t),
        h01((3.0 - 2.0 * t) * t * t),
        h11((t - 1.0) * t * t) {}
};

}  // namespace

void QuietSpan::fly(const Mat3& J, const Mat3& J_inv, double seconds) {
  length = seconds;
  end = start;
  // The first RK4 stage is start_rates (the rates of `start`, as the steps would compute them).
  if (powered) {
    fly_powered(end, J, J_inv, accel_body, torque_body, seconds, rates_of(start_rates), start_rates.accel_global);
    end_rates = powered_rates(end, J, J_inv, accel_body, torque_body);
    return;
  }
  translate(end, Vec3::Zero(), seconds);
  rotate(end, J, J_inv, Vec3::Zero(), false, seconds, rates_of(start_rates));
  end_rates = torque_free_rates(end, J, J_inv);
}

Vec3 QuietSpan::position_at(double tau) const {
  if (!powered) return start.position + (tau * length) * start.velocity;
  const Hermite h(tau);
  return h.h00 * start.position + (h.h10 * length) * start.velocity + h.h01 * end.position + (h.h11 * length) * end.velocity;
}

Vec3 QuietSpan::velocity_at(double tau) const {
  if (!powered) return start.velocity;
  const Hermite h(tau);
  return h.h00 * start.velocity + (h.h10 * length) * start_rates.accel_global + h.h01 * end.velocity +
         (h.h11 * length) * end_rates.accel_global;
}

Vec3 QuietSpan::rate_at(double tau) const {
  const Hermite h(tau);
  return h.h00 * start.omega_body + (h.h10 * length) * start_rates.omega_dot + h.h01 * end.omega_body +
         (h.h11 * length) * end_rates.omega_dot;
}

FreeBody QuietSpan::at(double tau) const {
  const Hermite h(tau);
  FreeBody b;
  b.position = position_at(tau);
  b.velocity = velocity_at(tau);
  const double a0[4] = {start.q.w(), start.q.x(), start.q.y(), start.q.z()};
  const double a1[4] = {end.q.w(), end.q.x(), end.q.y(), end.q.z()};
  double q[4];
  for (int i = 0; i < 4; ++i)
    q[i] = h.h00 * a0[i] + (h.h10 * length) * start_rates.q_dot[i] + h.h01 * a1[i] + (h.h11 * length) * end_rates.q_dot[i];
  b.q = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized();
  b.omega_body = rate_at(tau);
  return b;
}

Vec3 QuietSpan::rate_integral() const {
  return (0.5 * length) * (start.omega_body + end.omega_body) +
         (length * length / 12.0) * (start_rates.omega_dot - end_rates.omega_dot);
}

Mat3 QuietSpan::rate_outer_integral() const {
  static constexpr double kOffset = 0.3872983346207417;  // √(3/5)/2: the nodes on [0, 1] are ½ ∓ it and ½
  const Vec3 w1 = rate_at(0.5 - kOffset), w2 = rate_at(0.5), w3 = rate_at(0.5 + kOffset);
  return (length / 18.0) * (5.0 * w1 * w1.transpose() + 8.0 * w2 * w2.transpose() + 5.0 * w3 * w3.transpose());
}

}  // namespace spheres::plant
