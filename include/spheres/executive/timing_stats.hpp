// Per-task timing, F Prime rate-group style: wake-up lateness histogram (p50/p99/p99.9/max), run
// time min/avg/max, overruns (a job that did not finish before its next release, or started a
// whole period late). Fixed storage, updated from the task itself without allocation.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace spheres::exec {

class TimingStats {
 public:
  /// Lateness bins: 1 µs wide up to 1 ms, then 100 µs wide up to 100 ms, then one overflow bin.
  static constexpr int kFineBins = 1000;
  static constexpr int kCoarseBins = 990;

  void record(std::int64_t lateness_ns, std::int64_t run_ns, bool overrun);
  /// A job whose run time was not measured (lockstep samples run times: see lockstep_scheduler).
  void record_unmeasured(std::uint64_t jobs = 1) {
    bins_[0] += jobs;
    samples_ += jobs;
  }
  std::uint64_t samples() const { return samples_; }          ///< jobs
  std::uint64_t run_samples() const { return run_samples_; }  ///< jobs whose run time was measured
  std::uint64_t overruns() const { return overruns_; }
  /// Releases a periodic task let pass after an overrun: it skips to its next period rather than
  /// running a burst of catch-up jobs.
  void skip_periods(std::uint64_t n) { skipped_ += n; }
  std::uint64_t skipped_periods() const { return skipped_; }
  double lateness_percentile_us(double p) const;  ///< p in [0, 100]; bin upper edge
  /// Percent of jobs that woke `threshold_us` or more late (bin resolution: 1 µs below 1 ms,
  /// 100 µs above).
  double late_percent(double threshold_us) const;
  /// Run-time percentile of the measured jobs [µs] (same bins as lateness).
  double run_percentile_us(double p) const;
  /// Lateness histogram: count of bin i, and the bin's lower edge [µs] (plots).
  static constexpr int kBins = kFineBins + kCoarseBins + 1;
  std::uint64_t bin_count(int i) const { return bins_[static_cast<std::size_t>(i)]; }
  static double bin_lower_us(int i);
  double lateness_max_us() const { return static_cast<double>(max_lateness_ns_) * 1e-3; }
  double run_min_us() const { return run_samples_ ? static_cast<double>(min_run_ns_) * 1e-3 : 0.0; }
  double run_avg_us() const {
    return run_samples_ ? static_cast<double>(sum_run_ns_) * 1e-3 / static_cast<double>(run_samples_) : 0.0;
  }
  double run_max_us() const { return static_cast<double>(max_run_ns_) * 1e-3; }
  void merge(const TimingStats& other);
  void reset() { *this = TimingStats{}; }

 private:
  static std::size_t bin_of(std::int64_t ns);
  static double percentile(const std::array<std::uint64_t, kFineBins + kCoarseBins + 1>& bins, std::uint64_t n,
                           double p, double max_us);
  std::array<std::uint64_t, kFineBins + kCoarseBins + 1> bins_{};
  std::array<std::uint64_t, kFineBins + kCoarseBins + 1> run_bins_{};
  std::uint64_t samples_ = 0, overruns_ = 0, run_samples_ = 0, skipped_ = 0;
  std::int64_t max_lateness_ns_ = 0, min_run_ns_ = INT64_MAX, max_run_ns_ = 0;
  std::int64_t sum_run_ns_ = 0;
};

}  // namespace spheres::exec
