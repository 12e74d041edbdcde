// Rigid alignment of two point sets (rotation and translation, no scale), for comparing an
// estimated layout with the true one whatever frame the estimate was fixed in (the calibration's
// gauge, a benchmark's layout error). Header-only: Eigen alone, so a tool that compares layouts
// need not link the calibration library (and with it Ceres).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/SVD>

#include "spheres/math/types.hpp"

namespace spheres {

/// Rigid alignment (rotation + translation, no scale; Horn/Kabsch by SVD) of `estimate` onto
/// `truth`, pairing points by index: the RMS of the residual distances [m]. 0 for no points.
inline double rigid_aligned_rms(const std::vector<Vec3>& estimate, const std::vector<Vec3>& truth) {
  const std::size_t n = std::min(estimate.size(), truth.size());
  if (n == 0) return 0.0;
  Vec3 ce = Vec3::Zero(), ct = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    ce += estimate[i] / static_cast<double>(n);
    ct += truth[i] / static_cast<double>(n);
  }
  Mat3 h = Mat3::Zero();
  for (std::size_t i = 0; i < n; ++i) h += (estimate[i] - ce) * (truth[i] - ct).transpose();
  const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();  // a reflection is not a rigid motion: flip the weakest axis instead
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Mat3 r = svd.matrixV() * d * svd.matrixU().transpose();  // truth ≈ r (estimate − ce) + ct
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) sum += (r * (estimate[i] - ce) + ct - truth[i]).squaredNorm();
  return std::sqrt(sum / static_cast<double>(n));
}

}  // namespace spheres
