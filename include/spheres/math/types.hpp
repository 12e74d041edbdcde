// Eigen aliases used across spheres. Every quantity is SI (docs/DESIGN.md §1).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

namespace spheres {

using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

constexpr int kThrusterCount = 12;  ///< thrusters are numbered 1..12 (Tables 2.1, 2.3)
constexpr int kPairCount = 6;       ///< six back-to-back pairs (Section 2.3)

/// Body wrench [force; torque] per thruster, one column per thruster (column j is thruster j+1).
using Effectiveness = Eigen::Matrix<double, 6, kThrusterCount>;
using ThrusterVector = Eigen::Matrix<double, kThrusterCount, 1>;

}  // namespace spheres
