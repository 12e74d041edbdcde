#pragma once

#include <optional>

namespace spheres::app {

struct BenchPlantOptions {
  std::optional<int> spheres;  ///< 1..3; unset: run 1 and 3
  double seconds = 60.0;       ///< simulated seconds per case
  bool json = false;
  /// Step every millisecond with Plant::step instead of flying the plant's quiet spans
  /// (Plant::step_quiet) between the pattern's inputs, as the lockstep does.
  bool every_ms = false;
};

/// `sphere_sim bench plant`: wall time per simulated second with every sensor at its maximum
/// rate (IMU 100 Hz, global updates 8 Hz) and thrusters pulsing every control period.
int bench_plant(const BenchPlantOptions& options);

/// The plant alone, `spheres` spheres, `seconds` simulated: real-time factor, best of three runs,
/// with its quiet spans (or every millisecond stepped).
double plant_speedup(int spheres, double seconds, bool every_ms = false);

}  // namespace spheres::app
