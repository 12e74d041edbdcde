// Davenport's q-method (Section 3.3.3, Eqs. 3.26–3.32): the attitude quaternion that minimises
// Wahba's cost J = ½ Σ αᵢ |μᵢ − Θ νᵢ|² (Eq. 3.1) for body vectors μ and reference vectors ν.
#pragma once

#include "spheres/math/quaternion.hpp"

namespace spheres::estimation {

/// B = Σ αᵢ μᵢ νᵢᵀ (Eq. 3.28).
Mat3 attitude_profile(const Vec3* mu, const Vec3* nu, const double* alpha, int n);

/// K of Eq. 3.30 (symmetric, zero trace), with tr(Θ(q) Bᵀ) = qᵀ K q (Eq. 3.29).
Mat4 davenport_k(const Mat3& B);

struct QMethodResult {
  bool ok = false;          ///< a unique attitude: λ_max − λ_2 ≥ tolerance · λ0
  Quaternion q;             ///< normalised eigenvector of λ_max (Eq. 3.31), q4 ≥ 0
  double lambda0 = 0.0;     ///< Σ αᵢ (Eq. 3.27)
  double lambda_max = 0.0;
  double lambda_second = 0.0;
  double cost = 0.0;        ///< J = λ0 − λ_max (Eq. 3.32)
};

/// Eq. 3.31: reject (ok = false) when the two largest eigenvalues of K are within
/// `gap_tolerance · λ0` ("not enough data to determine a unique attitude") or the input is not finite.
/// Allocation-free (fixed-size 4×4 symmetric eigensolver).
QMethodResult q_method(const Vec3* mu, const Vec3* nu, const double* alpha, int n, double gap_tolerance);

}  // namespace spheres::estimation
