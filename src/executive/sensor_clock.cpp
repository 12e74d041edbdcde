#include "spheres/executive/sensor_clock.hpp"

#include <cstdlib>

namespace spheres::exec {

hal::Micros SensorClock::imu(hal::Micros stamp, hal::Micros now) {
  hal::Micros corr = correction_.load(std::memory_order_relaxed);
  if (!have_) {
    have_ = true;
    skew_ = stamp - now;
    last_stamp_ = stamp;
    return stamp - corr;
  }
  const hal::Micros step = stamp - last_stamp_;
  const hal::Micros moved = stamp - corr - now - skew_;
  const bool cadence_broken = step <= 0 || step > interval_ + kJumpUs;
  if (cadence_broken && std::llabs(moved) > kJumpUs) {
    corr += step - interval_;  // the corrected stamps go on at the interval they had
    correction_.store(corr, std::memory_order_relaxed);
    jumps_.fetch_add(1, std::memory_order_relaxed);
  } else if (step > 0 && step <= kJumpUs) {
    interval_ = step;
  }
  last_stamp_ = stamp;
  return stamp - corr;
}

bool SensorClock::other(hal::Micros stamp, hal::Micros now, hal::Micros max_age, hal::Micros& out) {
  out = stamp - correction_.load(std::memory_order_relaxed);
  if (!have_) return true;  // nothing to judge by before the first IMU sample
  const hal::Micros moved = out - now - skew_;
  if (moved > kJumpUs || moved < -(max_age + kJumpUs)) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  return true;
}

}  // namespace spheres::exec
