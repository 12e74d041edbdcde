// When a filter has lost the sphere, and what it does then (both filters, Section 3.5's
// re-acquisition from the memoryless fix of steps 1–10): an estimate more than kBeyondWalls outside
// the test volume cannot be the truth (the walls stop the shell), so it is a loss even while the
// update logic still accepts ranges; and while lost, the propagated position is held where it was
// last believed — inside the volume — at rest (InertialPropagator::hold), so a loss that lasts
// (spinning past the gyro range, a tank run dry against a wall) leaves the estimate in the room
// instead of kilometres away, and the vehicle holds its thrusters (vehicle.cpp) until the filter
// acquires again.
#pragma once

#include <algorithm>

#include "spheres/math/types.hpp"
#include "spheres/model/testbed.hpp"

namespace spheres::estimation {

inline constexpr double kBeyondWalls = 0.25;  ///< [m] beyond the walls: a shell radius and more

/// On the lab table only x and y count (z is the table's, fixed).
inline bool beyond_walls(const Testbed& tb, const Vec3& p) {
  for (int i = 0; i < (tb.gravity == GravityMode::Lab ? 2 : 3); ++i)
    if (p[i] < tb.volume_min[i] - kBeyondWalls || p[i] > tb.volume_max[i] + kBeyondWalls) return true;
  return false;
}

/// Where a lost filter holds: its last position, clamped into the volume.
inline Vec3 held_position(const Testbed& tb, const Vec3& p) {
  Vec3 h = p;
  for (int i = 0; i < (tb.gravity == GravityMode::Lab ? 2 : 3); ++i) h[i] = std::clamp(h[i], tb.volume_min[i], tb.volume_max[i]);
  return h;
}

}  // namespace spheres::estimation
