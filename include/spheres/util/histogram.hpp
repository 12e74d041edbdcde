// The p-th percentile of a histogram, shared by the timing figures (exec::TimingStats), the valve
// driver's on-time errors (plant::ValveTiming) and the bench's cyclictest baseline, so that all
// three rank a sample the same way: the percentile is the first bin at which the running count
// reaches round(p/100 · total), and at least the first sample.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace spheres::util {

/// Index of the bin holding the p-th percentile (p in [0, 100]) of `total` samples counted in
/// `counts[0..n)`; `n` when the bins hold fewer samples than the rank (the rest overflowed) or
/// `total` is 0. No allocation: usable from a real-time task.
inline std::size_t percentile_bin(const std::uint64_t* counts, std::size_t n, std::uint64_t total, double p) {
  if (total == 0) return n;
  const auto target = static_cast<std::uint64_t>(std::max(1.0, p / 100.0 * static_cast<double>(total) + 0.5));
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < n; ++i) {
    acc += counts[i];
    if (acc >= target) return i;
  }
  return n;
}

}  // namespace spheres::util
