// Attitude quaternion in the reference's convention (App. A; docs/DESIGN.md §1).
//
//   q = [q1 q2 q3 q4]^T, vector part first, scalar last: q = [n sin(θ/2); cos(θ/2)]   (A.7)
//   Θ(q) rotates a vector from the global (reference) frame into the body frame        (3.3, A.10)
//   composition q'' = q' * q means "q first, then q'", so Θ(q' * q) = Θ(q')Θ(q)          (A.17–A.21)
//   error quaternion q_e = q_d * q^-1: the rotation that takes the current attitude to
//   the desired one (A.22–A.26, find_error in B.3.6)
//   propagation q̇ = ½ Ω(ω) q with body rates ω                                          (A.27–A.28)
//
// Eigen::Quaternion stores its scalar first and composes in Hamilton order; it is deliberately
// not used here so that nothing can silently mix the two conventions.
#pragma once

#include <algorithm>
#include <cmath>

#include "spheres/math/types.hpp"

namespace spheres {

/// Scalar-last attitude quaternion. A plain value type: four doubles, no invariants enforced
/// (call normalized() where a unit quaternion is needed).
struct Quaternion {
  Vec4 v{0.0, 0.0, 0.0, 1.0};  ///< [q1 q2 q3 q4], q4 the scalar

  Quaternion() = default;
  Quaternion(double q1, double q2, double q3, double q4) : v(q1, q2, q3, q4) {}
  explicit Quaternion(const Vec4& coeffs) : v(coeffs) {}

  static Quaternion identity() { return {}; }

  double q1() const { return v[0]; }
  double q2() const { return v[1]; }
  double q3() const { return v[2]; }
  double q4() const { return v[3]; }
  Vec3 vec() const { return v.head<3>(); }
  double scalar() const { return v[3]; }
  double norm() const { return v.norm(); }
};

/// Cross-product matrix [a×] with [a×] b = a × b (Eq. 3.4 / A.11).
inline Mat3 skew(const Vec3& a) {
  Mat3 m;
  m << 0.0, -a.z(), a.y(),
       a.z(), 0.0, -a.x(),
       -a.y(), a.x(), 0.0;
  return m;
}

/// Rotation of θ about the unit axis n (Eq. A.7). The axis is normalised here.
inline Quaternion from_axis_angle(const Vec3& axis, double angle) {
  const Vec3 n = axis.normalized();
  const double s = std::sin(0.5 * angle);
  return {n.x() * s, n.y() * s, n.z() * s, std::cos(0.5 * angle)};
}

/// Divide by the length (A.9). A zero quaternion has no attitude; it maps to the identity rather
/// than to NaN so that degenerate input can never poison a state vector.
inline Quaternion normalized(const Quaternion& q) {
  const double n = q.norm();
  if (!(n > 0.0) || !std::isfinite(n)) return Quaternion::identity();
  return Quaternion(q.v / n);
}

/// Inverse of a unit quaternion: negate the vector part (Eq. A.8).
inline Quaternion inverse(const Quaternion& q) { return {-q.q1(), -q.q2(), -q.q3(), q.q4()}; }

/// Θ(q) = (q4² − qᵀq) I + 2 q qᵀ − 2 q4 [q×]: global → body (Eq. 3.3 / A.10).
inline Mat3 theta(const Quaternion& q) {
  const Vec3 e = q.vec();
  const double s = q.scalar();
  return (s * s - e.squaredNorm()) * Mat3::Identity() + 2.0 * e * e.transpose() - 2.0 * s * skew(e);
}

/// [q' *], the 4×4 matrix with q' * q = [q' *] q (Eq. A.19; equal to A.20).
inline Mat4 composition_matrix(const Quaternion& qp) {
  const double a = qp.q1(), b = qp.q2(), c = qp.q3(), d = qp.q4();
  Mat4 m;
  m << d, c, -b, a,
       -c, d, a, b,
       b, -a, d, c,
       -a, -b, -c, d;
  return m;
}

/// Composition q' * q: rotate by q first, then by q' (Eq. A.17–A.18); Θ(q' * q) = Θ(q')Θ(q).
inline Quaternion compose(const Quaternion& qp, const Quaternion& q) {
  return Quaternion(composition_matrix(qp) * q.v);
}

/// Error quaternion q_e = q_d * q⁻¹ (Eq. A.26), normalised as find_error() does (B.3.6).
/// Θ(q_e)Θ(q) = Θ(q_d): q_e is the change that takes the current attitude to the desired one.
inline Quaternion attitude_error(const Quaternion& q_desired, const Quaternion& q) {
  return normalized(compose(q_desired, inverse(q)));
}

/// Rotation angle of a unit quaternion in [0, π] (A.7), whichever sign the quaternion has:
/// 2 atan2(|q_vec|, |q4|), exact down to the smallest angles (acos of the scalar part alone cannot
/// tell angles below ~3e-8 rad from zero).
inline double rotation_angle(const Quaternion& q) {
  return 2.0 * std::atan2(q.v.head<3>().norm(), std::fabs(q.scalar()));
}

/// Ω(ω) of Eq. A.28, so that q̇ = ½ Ω(ω) q with ω the body rate (A.27).
inline Mat4 omega_matrix(const Vec3& w) {
  Mat4 m;
  m << 0.0, w.z(), -w.y(), w.x(),
       -w.z(), 0.0, w.x(), w.y(),
       w.y(), -w.x(), 0.0, w.z(),
       -w.x(), -w.y(), -w.z(), 0.0;
  return m;
}

/// The coefficients of the exact solution of q̇ = ½ Ω(ω) q over dt for a constant body rate ω:
/// q(dt) = c q + s Ω(ω) q. Ω(ω)² = −|ω|² I, so exp(½ Ω dt) = cos(|ω|dt/2) I + sin(|ω|dt/2)/|ω| Ω(ω);
/// the series form is used for tiny |ω|dt, where sin(x)/|ω| loses precision.
struct RotationCoefficients {
  double c, s;
};
inline RotationCoefficients rotation_coefficients(double rate, double dt) {
  const double half = 0.5 * rate * dt;
  if (half < 1e-4) {
    const double h2 = half * half;
    return {1.0 - 0.5 * h2 + h2 * h2 / 24.0, 0.5 * dt * (1.0 - h2 / 6.0 + h2 * h2 / 120.0)};
  }
  return {std::cos(half), std::sin(half) / rate};
}

/// Exact solution of q̇ = ½ Ω(ω) q over dt for a constant body rate ω (rotation_coefficients).
inline Quaternion propagate(const Quaternion& q, const Vec3& w, double dt) {
  const RotationCoefficients k = rotation_coefficients(w.norm(), dt);
  return Quaternion(k.c * q.v + k.s * (omega_matrix(w) * q.v));
}

}  // namespace spheres
