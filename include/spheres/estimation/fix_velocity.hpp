// The velocity two memoryless fixes imply (steps 1–10 of Section 3.5 solve position and attitude
// from one frame of ranges alone). A filter that lost its estimate restarts from it: its own
// velocity is what lost it — after a wall contact, say, the propagated velocity carries the impact
// the accelerometers integrated on top of a velocity that was never right, and the next
// prediction lands so far off that every range is gated out again, reacquisition after
// reacquisition. With fewer than two fresh fixes the restart assumes rest.
#pragma once

#include "spheres/hal/types.hpp"
#include "spheres/math/types.hpp"

namespace spheres::estimation {

class FixVelocity {
 public:
  /// A memoryless position fix of the frame flashed at t_us.
  void observe(const Vec3& position, hal::Micros t_us) {
    if (has_last_ && t_us <= last_us_) return;
    prev_ = last_;
    prev_us_ = last_us_;
    has_prev_ = has_last_;
    last_ = position;
    last_us_ = t_us;
    has_last_ = true;
  }
  /// (last − previous)/dt when the two fixes are 0.2–3 s apart and the last one is that fresh
  /// at `now_us`; else zero.
  Vec3 velocity(hal::Micros now_us) const {
    if (!has_prev_ || !has_last_) return Vec3::Zero();
    const double dt = static_cast<double>(last_us_ - prev_us_) * 1e-6;
    const double age = static_cast<double>(now_us - last_us_) * 1e-6;
    if (dt < kMinSpan || dt > kMaxSpan || age > kMaxSpan) return Vec3::Zero();
    return (last_ - prev_) / dt;
  }
  void clear() { has_prev_ = has_last_ = false; }

 private:
  static constexpr double kMinSpan = 0.2;  // [s] shorter: the fixes' 1–2 cm noise dominates
  static constexpr double kMaxSpan = 3.0;  // [s] longer: the velocity may have changed
  Vec3 prev_ = Vec3::Zero(), last_ = Vec3::Zero();
  hal::Micros prev_us_ = 0, last_us_ = 0;
  bool has_prev_ = false, has_last_ = false;
};

}  // namespace spheres::estimation
