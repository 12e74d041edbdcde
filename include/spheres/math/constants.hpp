// Mathematical constants, defined once (C++17 has no std::numbers).
#pragma once

namespace spheres {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kRadPerDeg = kPi / 180.0;

}  // namespace spheres
