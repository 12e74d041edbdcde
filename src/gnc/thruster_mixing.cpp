#include "spheres/gnc/thruster_mixing.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace spheres::gnc {
namespace {

// Pair-force → real body wrench [f; m] (per newton of pair force), about `center`.
Mat6 pair_wrench_matrix(const VehicleModel& v, const Vec3& center) {
  const Effectiveness e = effectiveness(v, 1.0, center);
  Mat6 p;
  for (int i = 0; i < kPairCount; ++i) p.col(i) = e.col(v.pairs[static_cast<std::size_t>(i)].positive - 1);
  return p;
}

std::vector<int> firing(const VehicleModel& v, const Vec6& pair_forces) {
  const double tol = 1e-9 * std::max(1.0, pair_forces.cwiseAbs().maxCoeff());
  std::vector<int> ids;
  for (int i = 0; i < kPairCount; ++i) {
    const ThrusterPair& pr = v.pairs[static_cast<std::size_t>(i)];
    if (pair_forces[i] > tol) ids.push_back(pr.positive);
    if (pair_forces[i] < -tol) ids.push_back(pr.negative);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace

Effectiveness effectiveness(const VehicleModel& v, double thrust, const Vec3& center) {
  Effectiveness e;
  for (int j = 0; j < kThrusterCount; ++j) {
    const Thruster& t = v.thrusters[static_cast<std::size_t>(j)];
    const Vec3 f = thrust * t.direction;
    e.col(j).head<3>() = f;
    e.col(j).tail<3>() = (t.position - center).cross(f);
  }
  return e;
}

double moment_arm(const VehicleModel& v) {
  double r = 0.0;
  for (const Thruster& t : v.thrusters) r = std::max(r, t.position.cross(t.direction).cwiseAbs().maxCoeff());
  return r;
}

PairMixing pair_mixing(const VehicleModel& v, const Vec3& center) {
  PairMixing m;
  m.moment_arm = moment_arm(v);
  Mat6 scale = Mat6::Identity();  // [f; m] → [f; m/r]
  scale.bottomRightCorner<3, 3>() /= m.moment_arm;
  m.pair_effectiveness = scale * pair_wrench_matrix(v, center);
  m.mixing = m.pair_effectiveness.inverse();
  return m;
}

Vec6 pair_forces(const PairMixing& mixing, const Vec6& wrench) {
  Vec6 scaled = wrench;
  scaled.tail<3>() /= mixing.moment_arm;
  return mixing.mixing * scaled;
}

ThrusterVector split_pairs(const VehicleModel& v, const Vec6& pf) {
  ThrusterVector f = ThrusterVector::Zero();
  for (int i = 0; i < kPairCount; ++i) {
    const ThrusterPair& pr = v.pairs[static_cast<std::size_t>(i)];
    if (pf[i] > 0.0) f[pr.positive - 1] = pf[i];
    else f[pr.negative - 1] = -pf[i];
  }
  return f;
}

AxisAuthority axis_authority(const VehicleModel& v, double thrust, const Vec3& center) {
  AxisAuthority a;
  const Mat6 inv = pair_wrench_matrix(v, center).inverse();
  for (int k = 0; k < 6; ++k) {
    const Vec6 x = inv.col(k);  // pair forces for a unit pure wrench along axis k
    const double scale = thrust / x.cwiseAbs().maxCoeff();
    (k < 3 ? a.max_force : a.max_torque)[k % 3] = scale;
    auto& sets = k < 3 ? a.force_thrusters : a.torque_thrusters;
    sets[static_cast<std::size_t>(2 * (k % 3))] = firing(v, x);
    sets[static_cast<std::size_t>(2 * (k % 3) + 1)] = firing(v, -x);
  }
  return a;
}

}  // namespace spheres::gnc
