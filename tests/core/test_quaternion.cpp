// Quaternion math against the reference's own expanded formulas (App. A, Eq. 3.5, find_error of
// B.3.6) — never against another library's convention.
#include <catch2/catch.hpp>

#include "../support/random.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/math/constants.hpp"

using namespace spheres;

namespace {


// Eq. 3.5 / A.12, typed in element by element.
Mat3 theta_expanded(const Quaternion& q) {
  const double q1 = q.q1(), q2 = q.q2(), q3 = q.q3(), q4 = q.q4();
  Mat3 m;
  m << q1 * q1 - q2 * q2 - q3 * q3 + q4 * q4, 2 * (q1 * q2 + q3 * q4), 2 * (q1 * q3 - q2 * q4),
       2 * (q1 * q2 - q3 * q4), -q1 * q1 + q2 * q2 - q3 * q3 + q4 * q4, 2 * (q2 * q3 + q1 * q4),
       2 * (q1 * q3 + q2 * q4), 2 * (q2 * q3 - q1 * q4), -q1 * q1 - q2 * q2 + q3 * q3 + q4 * q4;
  return m;
}

// Eq. A.14: the quaternion product q̃ q̃' ("q first, then q'"), expanded.
Quaternion product_a14(const Quaternion& q, const Quaternion& qp) {
  const double q1 = q.q1(), q2 = q.q2(), q3 = q.q3(), q4 = q.q4();
  const double p1 = qp.q1(), p2 = qp.q2(), p3 = qp.q3(), p4 = qp.q4();
  return {q1 * p4 + q2 * p3 - q3 * p2 + q4 * p1,
          -q1 * p3 + q2 * p4 + q3 * p1 + q4 * p2,
          q1 * p2 - q2 * p1 + q3 * p4 + q4 * p3,
          -q1 * p1 - q2 * p2 - q3 * p3 + q4 * p4};
}

// find_error() of B.3.6, quaternion part, before its normalisation.
Quaternion find_error_expanded(const Quaternion& target, const Quaternion& state) {
  const double q1 = state.q1(), q2 = state.q2(), q3 = state.q3(), q4 = state.q4();
  const double q1d = target.q1(), q2d = target.q2(), q3d = target.q3(), q4d = target.q4();
  return {-q1 * q4d - q2 * q3d + q3 * q2d + q4 * q1d,
          q1 * q3d - q2 * q4d - q3 * q1d + q4 * q2d,
          -q1 * q2d + q2 * q1d - q3 * q4d + q4 * q3d,
          q1 * q1d + q2 * q2d + q3 * q3d + q4 * q4d};
}

void require_close(const Mat3& a, const Mat3& b, double tol = 1e-12) {
  INFO("a =\n" << a << "\nb =\n" << b);
  REQUIRE((a - b).cwiseAbs().maxCoeff() < tol);
}
void require_close(const Quaternion& a, const Quaternion& b, double tol = 1e-12) {
  INFO("a = " << a.v.transpose() << "  b = " << b.v.transpose());
  REQUIRE((a.v - b.v).cwiseAbs().maxCoeff() <= tol);
}

}  // namespace

TEST_CASE("skew matrix is the cross product of Eq. 3.4", "[math][quaternion]") {
  test::Random rnd(1);
  for (int i = 0; i < 100; ++i) {
    const Vec3 a = rnd.vec3(3.0), b = rnd.vec3(3.0);
    REQUIRE((skew(a) * b - a.cross(b)).norm() < 1e-12);
    REQUIRE((skew(a) + skew(a).transpose()).norm() == 0.0);
  }
}

TEST_CASE("Θ(q) of Eq. 3.3 equals the expanded Eq. 3.5 and is a proper rotation", "[math][quaternion]") {
  test::Random rnd(2);
  for (int i = 0; i < 200; ++i) {
    const Quaternion q = rnd.unit_quaternion();
    const Mat3 t = theta(q);
    require_close(t, theta_expanded(q));
    require_close(t * t.transpose(), Mat3::Identity());
    REQUIRE(t.determinant() == Approx(1.0).margin(1e-12));
    // q and −q are the same attitude.
    require_close(theta(Quaternion(-q.v)), t);
  }
}

TEST_CASE("Θ(q) rotates global vectors into the body frame (A.7)", "[math][quaternion]") {
  // Body rotated by +θ about global z: its x axis points along (cos θ, sin θ, 0) in the global
  // frame, so Θ must map that vector to body x.
  const double th = 0.7;
  const Quaternion q = from_axis_angle(Vec3::UnitZ(), th);
  require_close(q, Quaternion(0.0, 0.0, std::sin(th / 2), std::cos(th / 2)));
  REQUIRE((theta(q) * Vec3(std::cos(th), std::sin(th), 0.0) - Vec3::UnitX()).norm() < 1e-12);
  REQUIRE((theta(q) * Vec3(-std::sin(th), std::cos(th), 0.0) - Vec3::UnitY()).norm() < 1e-12);
  // The rotation axis is the same in both frames.
  const Vec3 n = Vec3(1.0, -2.0, 0.5).normalized();
  REQUIRE((theta(from_axis_angle(n, 1.3)) * n - n).norm() < 1e-12);
}

TEST_CASE("composition q' * q follows A.16–A.21", "[math][quaternion]") {
  test::Random rnd(3);
  for (int i = 0; i < 200; ++i) {
    const Quaternion q = rnd.unit_quaternion(), qp = rnd.unit_quaternion();
    const Quaternion qpp = compose(qp, q);
    // A.17: q'' = q' * q is the product q̃ q̃' of A.14 (q first, then q').
    require_close(qpp, product_a14(q, qp));
    // A.21: Θ(q' * q) = Θ(q')Θ(q); A.15: Θ(q q') = Θ(q')Θ(q).
    require_close(theta(qpp), theta(qp) * theta(q));
    // A.20: [q'*] = q4' I + [[-[q'×], q'], [-q'^T, 0]].
    Mat4 a20 = qp.q4() * Mat4::Identity();
    a20.topLeftCorner<3, 3>() -= skew(qp.vec());
    a20.topRightCorner<3, 1>() += qp.vec();
    a20.bottomLeftCorner<1, 3>() -= qp.vec().transpose();
    REQUIRE((composition_matrix(qp) - a20).cwiseAbs().maxCoeff() < 1e-15);
    REQUIRE(qpp.norm() == Approx(1.0).margin(1e-12));
  }
  // Associativity and the identity element.
  const Quaternion a = rnd.unit_quaternion(), b = rnd.unit_quaternion(), c = rnd.unit_quaternion();
  require_close(compose(a, compose(b, c)), compose(compose(a, b), c));
  require_close(compose(Quaternion::identity(), a), a);
  require_close(compose(a, Quaternion::identity()), a);
}

TEST_CASE("inverse of A.8 undoes the rotation", "[math][quaternion]") {
  test::Random rnd(4);
  for (int i = 0; i < 100; ++i) {
    const Quaternion q = rnd.unit_quaternion();
    const Quaternion qi = inverse(q);
    require_close(qi, Quaternion(-q.q1(), -q.q2(), -q.q3(), q.q4()));
    require_close(compose(q, qi), Quaternion::identity());
    require_close(compose(qi, q), Quaternion::identity());
    require_close(theta(qi), theta(q).transpose());
  }
}

TEST_CASE("error quaternion q_e = q_d * q⁻¹ (A.26) equals find_error of B.3.6", "[math][quaternion]") {
  test::Random rnd(5);
  for (int i = 0; i < 200; ++i) {
    const Quaternion q = rnd.unit_quaternion(), qd = rnd.unit_quaternion();
    const Quaternion qe = attitude_error(qd, q);
    require_close(qe, normalized(find_error_expanded(qd, q)));
    // A.22: applying the error to the current attitude gives the desired one.
    require_close(theta(qe) * theta(q), theta(qd));
    require_close(theta(compose(qe, q)), theta(qd));
  }
  // The error of an attitude with itself is no rotation.
  const Quaternion q = rnd.unit_quaternion();
  REQUIRE(rotation_angle(attitude_error(q, q)) == Approx(0.0).margin(1e-7));
  // A 90° rotation about z from the identity.
  const Quaternion qe = attitude_error(from_axis_angle(Vec3::UnitZ(), kPi / 2), Quaternion::identity());
  require_close(qe, Quaternion(0, 0, std::sqrt(0.5), std::sqrt(0.5)));
  REQUIRE(rotation_angle(qe) == Approx(kPi / 2).epsilon(1e-12));
  // Small angles are resolved too (acos of the scalar part reads anything below ~3e-8 rad as 0),
  // with either sign of the quaternion and unnormalised.
  for (const double a : {1e-12, 3e-10, 2e-8, 1e-4, 3.0}) {
    INFO("angle " << a);
    const Quaternion r = from_axis_angle(Vec3(0.3, -0.5, 0.8).normalized(), a);
    REQUIRE(rotation_angle(r) == Approx(a).epsilon(1e-12));
    REQUIRE(rotation_angle(Quaternion(Vec4(-2.0 * r.v))) == Approx(a).epsilon(1e-12));
  }
}

TEST_CASE("Ω(ω) of A.28 and exact propagation for constant body rate", "[math][quaternion]") {
  test::Random rnd(6);
  SECTION("Ω is skew and squares to −|ω|² I") {
    for (int i = 0; i < 50; ++i) {
      const Vec3 w = rnd.vec3(2.0);
      const Mat4 o = omega_matrix(w);
      REQUIRE((o + o.transpose()).norm() == 0.0);
      REQUIRE((o * o + w.squaredNorm() * Mat4::Identity()).cwiseAbs().maxCoeff() < 1e-12);
    }
  }
  SECTION("matches fine RK4 integration of q̇ = ½ Ω(ω) q (A.27)") {
    for (int i = 0; i < 20; ++i) {
      const Quaternion q0 = rnd.unit_quaternion();
      const Vec3 w = rnd.vec3(1.5);
      const double dt = 0.37;
      Vec4 y = q0.v;
      const int n = 2000;
      const double h = dt / n;
      const Mat4 a = 0.5 * omega_matrix(w);
      for (int k = 0; k < n; ++k) {
        const Vec4 k1 = a * y, k2 = a * (y + 0.5 * h * k1), k3 = a * (y + 0.5 * h * k2), k4 = a * (y + h * k3);
        y += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
      }
      require_close(propagate(q0, w, dt), Quaternion(y), 1e-11);
    }
  }
  SECTION("body rates: rotation about body z by ω t, and the body-frame kinematics Θ̇ = −[ω×]Θ") {
    const Quaternion q = propagate(Quaternion::identity(), Vec3(0, 0, 0.5), 2.0);
    require_close(q, from_axis_angle(Vec3::UnitZ(), 1.0));
    // Rates are in the body frame: propagating by ω dt is composing the body rotation after q.
    const Quaternion q0 = rnd.unit_quaternion();
    const Vec3 w = rnd.vec3(1.0);
    const double dt = 0.8;
    require_close(propagate(q0, w, dt), compose(from_axis_angle(w, w.norm() * dt), q0), 1e-12);
    const double eps = 1e-6;
    const Mat3 dtheta = (theta(propagate(q0, w, eps)) - theta(propagate(q0, w, -eps))) / (2 * eps);
    require_close(dtheta, -skew(w) * theta(q0), 1e-8);
  }
  SECTION("tiny rates use the series without loss, zero rate is the identity map, norm is kept") {
    const Quaternion q0 = rnd.unit_quaternion();
    require_close(propagate(q0, Vec3::Zero(), 0.01), q0, 0.0);
    const Vec3 w(1e-7, -2e-7, 3e-7);
    require_close(propagate(q0, w, 0.01), compose(from_axis_angle(w, w.norm() * 0.01), q0), 1e-15);
    Quaternion q = q0;
    for (int k = 0; k < 100000; ++k) q = propagate(q, Vec3(0.3, -0.2, 0.9), 0.001);
    REQUIRE(q.norm() == Approx(1.0).margin(1e-9));
  }
}

TEST_CASE("normalisation (A.9) and degenerate input", "[math][quaternion]") {
  const Quaternion q = normalized(Quaternion(1, 2, 3, 4));
  REQUIRE(q.norm() == Approx(1.0).margin(1e-15));
  require_close(q, Quaternion(1 / std::sqrt(30.0), 2 / std::sqrt(30.0), 3 / std::sqrt(30.0), 4 / std::sqrt(30.0)));
  require_close(normalized(Quaternion(0, 0, 0, 0)), Quaternion::identity(), 0.0);
  require_close(normalized(Quaternion(std::nan(""), 0, 0, 1)), Quaternion::identity(), 0.0);
}
