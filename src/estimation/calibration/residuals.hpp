// The smoother's residuals (src/estimation/calibration/README.md). Attitudes are unit quaternions
// stored scalar last, [q1 q2 q3 q4] — the project's convention (docs/DESIGN.md §1), whose Θ(q) turns
// global vectors into body ones. The same four numbers read in Eigen's [x y z w] order are the
// body → global rotation (Θ(q)ᵀ = R_Eigen(q)), so Ceres' EigenQuaternionManifold fits them as is.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cstdint>
#include <vector>

#include "spheres/math/types.hpp"

namespace spheres::calibration {

/// One time of flight and what is known about it before solving: the receiver's motion from the
/// flash to the reception (in the body frame at the flash, from the IMU) and the range bias.
struct RangeObservation {
  int sphere = 0;          ///< index into the survey
  int flash = 0;           ///< index of the pose
  int beacon = 0;          ///< 0..4
  int face = 0, receiver = 0;
  double tof = 0.0;        ///< [s] as measured from the slot
  double dt = 0.0;         ///< [s] flash → reception
  Vec3 body_point = Vec3::Zero();  ///< Δp(dt) + ΔR(dt) σ: the receiver at reception, body frame at the flash
  Vec3 face_normal = Vec3::Zero(); ///< ΔR(dt) n: the face normal at reception, body frame at the flash
  Vec3 gravity_term = Vec3::Zero();  ///< ½ g dt², global (lab table)
  double bias = 0.0;       ///< [m] from the bias table at the current geometry (step 11 of Section 3.5)
};

/// Body → global rotation of a scalar-last unit quaternion applied to a point: s + 2w(v×s) + 2v×(v×s).
template <typename T>
void rotate(const T* q, const T* s, T* out) {
  const T c1[3] = {q[1] * s[2] - q[2] * s[1], q[2] * s[0] - q[0] * s[2], q[0] * s[1] - q[1] * s[0]};
  const T c2[3] = {q[1] * c1[2] - q[2] * c1[1], q[2] * c1[0] - q[0] * c1[2], q[0] * c1[1] - q[1] * c1[0]};
  for (int i = 0; i < 3; ++i) out[i] = s[i] + T(2) * (q[3] * c1[i] + c2[i]);
}

/// Hamilton product in [x y z w] order: R(a ⊗ b) = R(a) R(b).
template <typename T>
void multiply(const T* a, const T* b, T* out) {
  out[0] = a[3] * b[0] + b[3] * a[0] + a[1] * b[2] - a[2] * b[1];
  out[1] = a[3] * b[1] + b[3] * a[1] + a[2] * b[0] - a[0] * b[2];
  out[2] = a[3] * b[2] + b[3] * a[2] + a[0] * b[1] - a[1] * b[0];
  out[3] = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
}

/// The range residual, Eqs. 3.59–3.61 with motion: c (tof − δ_j) − bias − |t_j − x|, where the
/// receiver at reception is x = r + v dt + R(q) s + ½ g dt². Divided by σ. Analytic Jacobians (it is
/// the bulk of the problem: one per time of flight). Blocks: [r v] (6), q (4), [t_j δ_j] (4), c (1).
class RangeCost final : public ceres::SizedCostFunction<1, 6, 4, 4, 1> {
 public:
  RangeCost(const RangeObservation* obs, double sigma) : obs_(obs), inv_sigma_(1.0 / sigma) {}
  bool Evaluate(double const* const* p, double* residual, double** jacobians) const override;
  /// The residual in metres at the given parameters (no Jacobian).
  static double metres(const RangeObservation& o, const double* pv, const double* q, const double* beacon, double c);
  /// One row: the residual over σ and, where `rows[b]` is not null, its Jacobian row for block b.
  static bool row(const RangeObservation& o, double inv_sigma, double const* const* p, double* residual, double** rows);

 private:
  const RangeObservation* obs_;  // owned by the problem builder, outlives the problem
  double inv_sigma_;
};

/// Robust losses applied to each residual on its own (Section "residuals" of the README): a
/// reception's echo must not discount the other receivers that heard the same pulse.
enum class RobustKind { None, Huber, Cauchy };

/// The times of flight one sphere received from one beacon after one flash: they share every
/// parameter block, so they form one residual block (Ceres' per-block costs dominate otherwise).
/// Each residual is robustified by the square-root form r' = sign(r) √ρ(r²), J' = (dr'/dr) J —
/// the cost is the robust cost and the gradient is exact. Receptions marked in `dropped` (echoes,
/// after the first pass) contribute nothing.
class RangeGroupCost final : public ceres::CostFunction {
 public:
  RangeGroupCost(const RangeObservation* first, int count, double sigma, RobustKind kind, double scale,
                 const std::vector<std::uint8_t>* dropped, std::size_t first_index);
  bool Evaluate(double const* const* p, double* residual, double** jacobians) const override;

 private:
  const RangeObservation* first_;
  int count_;
  double inv_sigma_;
  RobustKind kind_;
  double k_;
  const std::vector<std::uint8_t>* dropped_;
  std::size_t first_index_;
};

/// IMU tie of the attitude from flash k to k+1: Log(ΔR_measᵀ R_kᵀ R_k+1) + b_g dt, over σ.
struct RotationTie {
  double m[4];  // ΔR_meas as a scalar-last quaternion
  double dt, inv_sigma;
  template <typename T>
  bool operator()(const T* q0, const T* q1, const T* bg, T* r) const {
    const T c0[4] = {-q0[0], -q0[1], -q0[2], q0[3]};
    T rel[4];
    multiply(c0, q1, rel);
    const T cm[4] = {T(-m[0]), T(-m[1]), T(-m[2]), T(m[3])};
    T e[4];
    multiply(cm, rel, e);
    const T sign = e[3] < T(0) ? T(-1) : T(1);  // the short way round
    for (int i = 0; i < 3; ++i) r[i] = (T(2) * sign * e[i] + bg[i] * T(dt)) * T(inv_sigma);
    return true;
  }
};

/// IMU tie of position and velocity from flash k to k+1 (a preintegration in the body frame at k):
///   v₁ − v₀ − R₀(Δv − b_a dt) − g dt,   r₁ − r₀ − v₀ dt − R₀(Δp − ½ b_a dt²) − ½ g dt².
struct TranslationTie {
  double dv[3], dp[3], g[3];
  double dt, inv_sigma_v, inv_sigma_p;
  template <typename T>
  bool operator()(const T* pv0, const T* pv1, const T* q0, const T* ba, T* r) const {
    T a[3], b[3];
    for (int i = 0; i < 3; ++i) {
      a[i] = T(dv[i]) - ba[i] * T(dt);
      b[i] = T(dp[i]) - T(0.5 * dt * dt) * ba[i];
    }
    T ra[3], rb[3];
    rotate(q0, a, ra);
    rotate(q0, b, rb);
    for (int i = 0; i < 3; ++i) {
      r[i] = (pv1[3 + i] - pv0[3 + i] - ra[i] - T(g[i] * dt)) * T(inv_sigma_v);
      r[3 + i] = (pv1[i] - pv0[i] - pv0[3 + i] * T(dt) - rb[i] - T(0.5 * g[i] * dt * dt)) * T(inv_sigma_p);
    }
    return true;
  }
};

/// The gauge (README): the layout's centroid and its orientation about the centroid held to the
/// nominal layout's, Σ(t_j − n_j)/5 = 0 and Σ X_j × (t_j − n_j) / Σ|X_j|² = 0 (X_j = n_j − centroid:
/// the first-order rotation of the layout), each over σ_g. Linear: analytic Jacobians.
class GaugeCost final : public ceres::SizedCostFunction<6, 4, 4, 4, 4, 4> {
 public:
  GaugeCost(const std::array<Vec3, 5>& nominal, double sigma);
  bool Evaluate(double const* const* p, double* residual, double** jacobians) const override;

 private:
  std::array<Vec3, 5> nominal_;
  std::array<Vec3, 5> arm_;  // X_j
  double inv_sigma_, inv_spread_;
};

/// A Gaussian prior on a parameter block: (x − mean) ⊙ inv_sigma.
class PriorCost final : public ceres::CostFunction {
 public:
  PriorCost(std::vector<double> mean, std::vector<double> inv_sigma);
  bool Evaluate(double const* const* p, double* residual, double** jacobians) const override;

 private:
  std::vector<double> mean_, inv_sigma_;
};

/// A measured distance between two beacons: (|t_a − t_b| − d)/σ.
struct DistanceCost {
  double d, inv_sigma;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    const T dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    r[0] = (ceres::sqrt(dx * dx + dy * dy + dz * dz) - T(d)) * T(inv_sigma);
    return true;
  }
};

}  // namespace spheres::calibration
