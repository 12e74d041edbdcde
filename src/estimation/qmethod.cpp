#include "spheres/estimation/qmethod.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace spheres::estimation {

Mat3 attitude_profile(const Vec3* mu, const Vec3* nu, const double* alpha, int n) {
  Mat3 B = Mat3::Zero();
  for (int i = 0; i < n; ++i) B.noalias() += (alpha ? alpha[i] : 1.0) * mu[i] * nu[i].transpose();
  return B;
}

Mat4 davenport_k(const Mat3& B) {
  const double tr = B.trace();
  Mat4 K;
  // Eq. 3.30, scalar-last quaternion.
  K << 2.0 * B(0, 0) - tr, B(0, 1) + B(1, 0), B(0, 2) + B(2, 0), B(1, 2) - B(2, 1),
       B(0, 1) + B(1, 0), 2.0 * B(1, 1) - tr, B(1, 2) + B(2, 1), B(2, 0) - B(0, 2),
       B(0, 2) + B(2, 0), B(1, 2) + B(2, 1), 2.0 * B(2, 2) - tr, B(0, 1) - B(1, 0),
       B(1, 2) - B(2, 1), B(2, 0) - B(0, 2), B(0, 1) - B(1, 0), tr;
  return K;
}

QMethodResult q_method(const Vec3* mu, const Vec3* nu, const double* alpha, int n, double gap_tolerance) {
  QMethodResult out;
  if (n < 1) return out;
  double lambda0 = 0.0;
  for (int i = 0; i < n; ++i) lambda0 += alpha ? alpha[i] : 1.0;  // Eq. 3.27
  const Mat3 B = attitude_profile(mu, nu, alpha, n);                // Eq. 3.28
  if (!B.allFinite() || !(lambda0 > 0.0) || !std::isfinite(lambda0)) return out;
  const Mat4 K = davenport_k(B);                                    // Eq. 3.30
  Eigen::SelfAdjointEigenSolver<Mat4> eig(K);                       // fixed size: no allocation
  if (eig.info() != Eigen::Success) return out;
  const Vec4 ev = eig.eigenvalues();  // ascending
  Vec4 q = eig.eigenvectors().col(3);
  if (q[3] < 0.0) q = -q;
  out.lambda0 = lambda0;
  out.lambda_max = ev[3];
  out.lambda_second = ev[2];
  out.cost = lambda0 - ev[3];  // Eq. 3.32
  out.q = normalized(Quaternion(q));
  out.ok = q.allFinite() && (ev[3] - ev[2]) >= gap_tolerance * lambda0;
  return out;
}

}  // namespace spheres::estimation
