// The sensor clock watch: the clock that stamps a vehicle's sensor data (IMU samples, the IR flash
// and its times of flight) is not the flight computer's clock (Hardware::now_us, which the
// scheduler follows). A jump of the stamping clock — a timer reset, a wrap — would make PADS
// propagate over a step of seconds forward, or drop every sample behind it as out of order
// (Section 3.2.1 integrates over the stamps' intervals), so the vehicle watches the stamps
// against its own clock and re-bases them when they jump.
//
// A jump is a break of the IMU stamps' cadence (a step ≤ 0, or more than kJumpUs beyond the
// previous interval) that also moves the stamps against the flight clock by more than kJumpUs
// from where the first sample put them. Neither alone is one: a stall of the flight software makes
// samples late against its clock with an intact cadence, lost samples make a gap in the stamps the
// flight clock shares. A jump is taken out whole, to the microsecond: the corrected stamps keep the
// interval of the samples before it, so lockstep runs stay bit-reproducible. Events of the other
// sensors carry stamps that must lie at most kJumpUs ahead of and `max_age` behind the flight
// clock (corrected); others — those between a jump and the IMU sample that reveals it — are dropped
// and counted.
//
// Real time: no allocation, no lock; called only from the hardware's thread (the counters are
// atomics for the report).
#pragma once

#include <atomic>
#include <cstdint>

#include "spheres/hal/types.hpp"

namespace spheres::exec {

class SensorClock {
 public:
  static constexpr hal::Micros kJumpUs = 100000;  ///< 100 ms: more than a sample gap or a stall can move them

  /// An IMU sample's stamp, taken at flight-clock time `now`: the corrected stamp.
  hal::Micros imu(hal::Micros stamp, hal::Micros now);
  /// Another sensor's stamp: false (drop the event) when it cannot be placed; else `out` corrected.
  bool other(hal::Micros stamp, hal::Micros now, hal::Micros max_age, hal::Micros& out);

  std::uint64_t jumps() const { return jumps_.load(std::memory_order_relaxed); }
  std::uint64_t rejected() const { return rejected_.load(std::memory_order_relaxed); }
  /// What has been taken out of the stamps so far [µs] (the sum of the jumps).
  hal::Micros correction_us() const { return correction_.load(std::memory_order_relaxed); }

 private:
  bool have_ = false;
  hal::Micros skew_ = 0;        ///< stamp − flight clock of the first IMU sample
  hal::Micros last_stamp_ = 0;  ///< the previous IMU stamp as it came
  hal::Micros interval_ = 0;    ///< the previous regular interval of the IMU stamps
  std::atomic<hal::Micros> correction_{0};
  std::atomic<std::uint64_t> jumps_{0}, rejected_{0};
};

}  // namespace spheres::exec
