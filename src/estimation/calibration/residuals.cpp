#include "residuals.hpp"

#include <algorithm>
#include <cmath>

namespace spheres::calibration {
namespace {

// x = r + v dt + R(q) s + o and, when asked, ∂(R(q) s)/∂q for q = [x y z w] (ambient, 3×4):
// R s = s + 2w (v×s) + 2 v×(v×s), so ∂/∂w = 2 v×s and ∂/∂v = −2w[s×] + 2((v·s)I + v sᵀ − 2 s vᵀ).
void receiver_position(const RangeObservation& o, const double* pv, const double* q, double* x, double* dq) {
  const double s[3] = {o.body_point.x(), o.body_point.y(), o.body_point.z()};
  double rs[3];
  rotate(q, s, rs);
  for (int i = 0; i < 3; ++i) x[i] = pv[i] + pv[3 + i] * o.dt + rs[i] + o.gravity_term[i];
  if (!dq) return;
  const Eigen::Map<const Vec3> v(q);
  const double w = q[3];
  const Vec3 sv(s[0], s[1], s[2]);
  Mat3 sx;
  sx << 0, -sv.z(), sv.y(), sv.z(), 0, -sv.x(), -sv.y(), sv.x(), 0;
  const Mat3 dv = -2.0 * w * sx + 2.0 * (v.dot(sv) * Mat3::Identity() + v * sv.transpose() - 2.0 * sv * v.transpose());
  const Vec3 dw = 2.0 * v.cross(sv);
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) dq[i * 4 + k] = dv(i, k);
    dq[i * 4 + 3] = dw[i];
  }
}

}  // namespace

double RangeCost::metres(const RangeObservation& o, const double* pv, const double* q, const double* beacon, double c) {
  double x[3];
  receiver_position(o, pv, q, x, nullptr);
  const double d = std::sqrt((beacon[0] - x[0]) * (beacon[0] - x[0]) + (beacon[1] - x[1]) * (beacon[1] - x[1]) +
                             (beacon[2] - x[2]) * (beacon[2] - x[2]));
  return c * (o.tof - beacon[3]) - o.bias - d;
}

bool RangeCost::Evaluate(double const* const* p, double* residual, double** jacobians) const {
  return row(*obs_, inv_sigma_, p, residual, jacobians);
}

bool RangeCost::row(const RangeObservation& o, double inv_sigma, double const* const* p, double* residual,
                    double** jacobians) {
  const double* pv = p[0];
  const double* q = p[1];
  const double* b = p[2];
  const double c = p[3][0];
  double x[3], dq[12];
  receiver_position(o, pv, q, x, jacobians && jacobians[1] ? dq : nullptr);
  const double d[3] = {b[0] - x[0], b[1] - x[1], b[2] - x[2]};
  const double rho = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  if (!(rho > 1e-9)) return false;
  const double u[3] = {d[0] / rho, d[1] / rho, d[2] / rho};
  residual[0] = (c * (o.tof - b[3]) - o.bias - rho) * inv_sigma;
  if (!jacobians) return true;
  const double k = inv_sigma;
  if (jacobians[0]) {  // ∂r/∂x = +uᵀ/σ
    for (int i = 0; i < 3; ++i) {
      jacobians[0][i] = u[i] * k;
      jacobians[0][3 + i] = u[i] * o.dt * k;
    }
  }
  if (jacobians[1]) {
    for (int j = 0; j < 4; ++j) jacobians[1][j] = k * (u[0] * dq[j] + u[1] * dq[4 + j] + u[2] * dq[8 + j]);
  }
  if (jacobians[2]) {
    for (int i = 0; i < 3; ++i) jacobians[2][i] = -u[i] * k;
    jacobians[2][3] = -c * k;
  }
  if (jacobians[3]) jacobians[3][0] = (o.tof - b[3]) * k;
  return true;
}

RangeGroupCost::RangeGroupCost(const RangeObservation* first, int count, double sigma, RobustKind kind, double scale,
                               const std::vector<std::uint8_t>* dropped, std::size_t first_index)
    : first_(first), count_(count), inv_sigma_(1.0 / sigma), kind_(kind), k_(scale), dropped_(dropped),
      first_index_(first_index) {
  set_num_residuals(count);
  for (int size : {6, 4, 4, 1}) mutable_parameter_block_sizes()->push_back(size);
}

bool RangeGroupCost::Evaluate(double const* const* p, double* residual, double** jacobians) const {
  static constexpr int kSizes[4] = {6, 4, 4, 1};
  for (int i = 0; i < count_; ++i) {
    double* rows[4] = {nullptr, nullptr, nullptr, nullptr};
    if (jacobians)
      for (int b = 0; b < 4; ++b)
        if (jacobians[b]) rows[b] = jacobians[b] + i * kSizes[b];
    double& r = residual[i];
    const bool drop = (*dropped_)[first_index_ + static_cast<std::size_t>(i)] != 0;
    if (drop || !RangeCost::row(first_[i], inv_sigma_, p, &r, jacobians ? rows : nullptr)) {
      if (!drop) return false;
      r = 0.0;
      for (int b = 0; b < 4; ++b)
        if (rows[b]) std::fill(rows[b], rows[b] + kSizes[b], 0.0);
      continue;
    }
    const double a = std::fabs(r);
    double robust = r, slope = 1.0;  // r' and dr'/dr
    if (kind_ == RobustKind::Huber && a > k_) {
      robust = std::copysign(std::sqrt(2.0 * k_ * a - k_ * k_), r);
      slope = k_ / std::fabs(robust);
    } else if (kind_ == RobustKind::Cauchy && a > 1e-12) {
      const double rho = k_ * k_ * std::log1p(r * r / (k_ * k_));
      robust = std::copysign(std::sqrt(rho), r);
      slope = (a / (1.0 + r * r / (k_ * k_))) / std::fabs(robust);
    }
    r = robust;
    for (int b = 0; b < 4; ++b)
      if (rows[b])
        for (int k = 0; k < kSizes[b]; ++k) rows[b][k] *= slope;
  }
  return true;
}

GaugeCost::GaugeCost(const std::array<Vec3, 5>& nominal, double sigma) : nominal_(nominal), inv_sigma_(1.0 / sigma) {
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& n : nominal) centroid += n / 5.0;
  double spread = 0.0;
  for (std::size_t j = 0; j < 5; ++j) {
    arm_[j] = nominal[j] - centroid;
    spread += arm_[j].squaredNorm();
  }
  inv_spread_ = 1.0 / spread;
}

bool GaugeCost::Evaluate(double const* const* p, double* residual, double** jacobians) const {
  Vec3 t = Vec3::Zero(), r = Vec3::Zero();
  for (std::size_t j = 0; j < 5; ++j) {
    const Vec3 d = Eigen::Map<const Vec3>(p[j]) - nominal_[j];
    t += d / 5.0;
    r += arm_[j].cross(d) * inv_spread_;
  }
  for (int i = 0; i < 3; ++i) {
    residual[i] = t[i] * inv_sigma_;
    residual[3 + i] = r[i] * inv_sigma_;
  }
  if (!jacobians) return true;
  for (std::size_t j = 0; j < 5; ++j) {
    if (!jacobians[j]) continue;
    Eigen::Map<Eigen::Matrix<double, 6, 4, Eigen::RowMajor>> J(jacobians[j]);
    J.setZero();
    J.block<3, 3>(0, 0) = Mat3::Identity() * (inv_sigma_ / 5.0);
    Mat3 ax;  // ∂(X × d)/∂d = [X×]
    const Vec3& a = arm_[j];
    ax << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
    J.block<3, 3>(3, 0) = ax * (inv_sigma_ * inv_spread_);
  }
  return true;
}

PriorCost::PriorCost(std::vector<double> mean, std::vector<double> inv_sigma)
    : mean_(std::move(mean)), inv_sigma_(std::move(inv_sigma)) {
  set_num_residuals(static_cast<int>(mean_.size()));
  mutable_parameter_block_sizes()->push_back(static_cast<std::int32_t>(mean_.size()));
}

bool PriorCost::Evaluate(double const* const* p, double* residual, double** jacobians) const {
  const std::size_t n = mean_.size();
  for (std::size_t i = 0; i < n; ++i) residual[i] = (p[0][i] - mean_[i]) * inv_sigma_[i];
  if (jacobians && jacobians[0]) {
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t k = 0; k < n; ++k) jacobians[0][i * n + k] = i == k ? inv_sigma_[i] : 0.0;
  }
  return true;
}

}  // namespace spheres::calibration
