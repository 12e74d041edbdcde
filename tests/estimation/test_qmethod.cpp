// Step 10 of Section 3.5: Davenport's q-method (Eqs. 3.26–3.32) against an independent solution of
// Wahba's problem (Eq. 3.1) by singular value decomposition, written here with Eigen::JacobiSVD:
// B = Σ αᵢ μᵢ νᵢᵀ = U S Vᵀ, Θ* = U diag(1, 1, det U det V) Vᵀ (Markley's SVD method).
#include <cmath>
#include <vector>

#include <Eigen/SVD>
#include <catch2/catch.hpp>

#include "../support/random.hpp"
#include "spheres/estimation/qmethod.hpp"

using namespace spheres;
using estimation::q_method;

namespace {

Mat3 wahba_svd(const std::vector<Vec3>& mu, const std::vector<Vec3>& nu, const std::vector<double>& alpha) {
  Mat3 B = Mat3::Zero();
  for (std::size_t i = 0; i < mu.size(); ++i) B += alpha[i] * mu[i] * nu[i].transpose();
  Eigen::JacobiSVD<Mat3> svd(B, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const double d = svd.matrixU().determinant() * svd.matrixV().determinant();
  return svd.matrixU() * Eigen::Vector3d(1.0, 1.0, d).asDiagonal() * svd.matrixV().transpose();
}

double wahba_cost(const Mat3& Th, const std::vector<Vec3>& mu, const std::vector<Vec3>& nu, const std::vector<double>& a) {
  double j = 0.0;
  for (std::size_t i = 0; i < mu.size(); ++i) j += 0.5 * a[i] * (mu[i] - Th * nu[i]).squaredNorm();  // Eq. 3.1
  return j;
}

Vec3 unit(test::Random& r) { return r.vec3(1.0).normalized(); }

}  // namespace

TEST_CASE("q-method: exact attitude from noise-free vectors (Eq. 3.31)", "[estimation][qmethod][step10]") {
  test::Random rnd(101);
  for (int trial = 0; trial < 50; ++trial) {
    const Quaternion q = rnd.unit_quaternion();
    const int n = 2 + trial % 8;
    std::vector<Vec3> mu, nu;
    for (int i = 0; i < n; ++i) {
      nu.push_back(unit(rnd));
      mu.push_back(theta(q) * nu.back());  // μ = Θ ν (Eq. 3.2)
    }
    const auto r = q_method(mu.data(), nu.data(), nullptr, n, 1e-3);
    REQUIRE(r.ok);
    REQUIRE(rotation_angle(attitude_error(q, r.q)) < 1e-7);
    REQUIRE((theta(r.q) - theta(q)).norm() < 1e-7);
    REQUIRE(r.lambda0 == Approx(n));           // Eq. 3.27 with unit weights
    REQUIRE(r.cost == Approx(0.0).margin(1e-9));  // Eq. 3.32: J = λ0 − λ_max = 0
    REQUIRE(r.q.q4() >= 0.0);
  }
}

TEST_CASE("q-method agrees with an SVD solution of Wahba's problem on random weighted sets",
          "[estimation][qmethod][step10]") {
  test::Random rnd(102);
  for (int trial = 0; trial < 200; ++trial) {
    const Quaternion q = rnd.unit_quaternion();
    const int n = 2 + trial % 12;
    const double noise = 0.02 + 0.3 * rnd.uniform(0.0, 1.0);
    std::vector<Vec3> mu, nu;
    std::vector<double> alpha;
    for (int i = 0; i < n; ++i) {
      nu.push_back(unit(rnd));
      mu.push_back((theta(q) * nu.back() + noise * rnd.vec3(1.0)).normalized());
      alpha.push_back(rnd.uniform(0.1, 3.0));
    }
    const Mat3 svd = wahba_svd(mu, nu, alpha);
    const auto r = q_method(mu.data(), nu.data(), alpha.data(), n, 1e-9);
    REQUIRE(r.ok);
    INFO("trial " << trial << ", n = " << n);
    REQUIRE((theta(r.q) - svd).norm() < 1e-7);
    // Both minimise Eq. 3.1; the q-method's cost also equals λ0 − λ_max (Eq. 3.32).
    REQUIRE(wahba_cost(theta(r.q), mu, nu, alpha) == Approx(wahba_cost(svd, mu, nu, alpha)).margin(1e-9));
    REQUIRE(r.cost == Approx(wahba_cost(svd, mu, nu, alpha)).margin(1e-9));
  }
}

TEST_CASE("q-method: K of Eq. 3.30 turns tr(Θ Bᵀ) into qᵀ K q (Eq. 3.29)", "[estimation][qmethod][step10]") {
  test::Random rnd(103);
  for (int trial = 0; trial < 50; ++trial) {
    Mat3 B;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) B(i, j) = rnd.uniform(-1.0, 1.0);
    const Mat4 K = estimation::davenport_k(B);
    REQUIRE((K - K.transpose()).norm() == 0.0);
    REQUIRE(K.trace() == Approx(0.0).margin(1e-12));
    const Quaternion q = rnd.unit_quaternion();
    REQUIRE((q.v.transpose() * K * q.v)(0, 0) == Approx((theta(q) * B.transpose()).trace()).margin(1e-12));
  }
}

TEST_CASE("q-method rejects too little data: the two largest eigenvalues coincide", "[estimation][qmethod][step10]") {
  test::Random rnd(104);
  const Quaternion q = rnd.unit_quaternion();
  const Vec3 a = unit(rnd);
  SECTION("one vector") {
    const Vec3 mu = theta(q) * a;
    REQUIRE_FALSE(q_method(&mu, &a, nullptr, 1, 0.02).ok);
  }
  SECTION("parallel vectors") {
    const Vec3 nu[3] = {a, a, -a};
    const Vec3 mu[3] = {theta(q) * a, theta(q) * a, -(theta(q) * a)};
    const auto r = q_method(mu, nu, nullptr, 3, 0.02);
    REQUIRE_FALSE(r.ok);
    REQUIRE(r.lambda_max - r.lambda_second == Approx(0.0).margin(1e-9));
  }
  SECTION("two vectors 2° apart fail a 10 % gap, 60° apart pass") {
    const Vec3 b = (a + std::tan(2.0 * M_PI / 180.0) * a.unitOrthogonal()).normalized();
    const Vec3 c = (a + std::tan(60.0 * M_PI / 180.0) * a.unitOrthogonal()).normalized();
    const Vec3 nu1[2] = {a, b}, mu1[2] = {theta(q) * a, theta(q) * b};
    const Vec3 nu2[2] = {a, c}, mu2[2] = {theta(q) * a, theta(q) * c};
    REQUIRE_FALSE(q_method(mu1, nu1, nullptr, 2, 0.1).ok);
    REQUIRE(q_method(mu2, nu2, nullptr, 2, 0.1).ok);
  }
  SECTION("no vectors and non-finite vectors") {
    const Vec3 bad[2] = {Vec3(NAN, 0, 0), a};
    REQUIRE_FALSE(q_method(bad, bad, nullptr, 0, 0.02).ok);
    REQUIRE_FALSE(q_method(bad, bad, nullptr, 2, 0.02).ok);
  }
}
