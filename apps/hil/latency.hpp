// Latency figures of the HIL wires in real time: a fixed histogram any thread may
// add to without allocating or locking (relaxed atomic counters), read once at the end. Bins:
// 1 µs up to 2 ms, then 100 µs up to 100 ms, then one overflow bin; the maximum is kept exactly.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <time.h>

namespace spheres::hilnode {

inline std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

class LatencyHistogram {
 public:
  static constexpr int kFine = 2000;    // 1 µs bins: 0 .. 2 ms
  static constexpr int kCoarse = 980;   // 100 µs bins: 2 .. 100 ms
  void add_ns(std::int64_t ns) {
    const std::int64_t us = std::max<std::int64_t>(0, ns / 1000);
    std::size_t bin;
    if (us < kFine) bin = static_cast<std::size_t>(us);
    else if (us < kFine + 100LL * kCoarse) bin = static_cast<std::size_t>(kFine + (us - kFine) / 100);
    else bin = kFine + kCoarse;
    bins_[bin].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    std::int64_t m = max_us_.load(std::memory_order_relaxed);
    while (us > m && !max_us_.compare_exchange_weak(m, us, std::memory_order_relaxed)) {
    }
  }
  std::uint64_t count() const { return count_.load(); }
  double max_us() const { return static_cast<double>(max_us_.load()); }
  /// The upper edge of the bin holding the p-th percentile [µs]; 0 when empty.
  double percentile_us(double p) const {
    const std::uint64_t n = count();
    if (n == 0) return 0.0;
    const auto rank = static_cast<std::uint64_t>(p / 100.0 * static_cast<double>(n - 1)) + 1;
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < bins_.size(); ++b) {
      seen += bins_[b].load(std::memory_order_relaxed);
      if (seen >= rank) {
        if (b < kFine) return static_cast<double>(b + 1);
        if (b < kFine + kCoarse) return static_cast<double>(kFine + 100 * (b - kFine + 1));
        return max_us();
      }
    }
    return max_us();
  }

 private:
  std::array<std::atomic<std::uint32_t>, kFine + kCoarse + 1> bins_{};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> max_us_{0};
};

}  // namespace spheres::hilnode
