#include "spheres/executive/timing_stats.hpp"

#include <algorithm>

namespace spheres::exec {

void TimingStats::record(std::int64_t lateness_ns, std::int64_t run_ns, bool overrun) {
  const std::int64_t late = std::max<std::int64_t>(0, lateness_ns);
  const std::int64_t us = late / 1000;
  std::size_t bin;
  if (us < kFineBins) bin = static_cast<std::size_t>(us);
  else if (us < kFineBins + static_cast<std::int64_t>(kCoarseBins) * 100) bin = static_cast<std::size_t>(kFineBins + (us - kFineBins) / 100);
  else bin = kFineBins + kCoarseBins;
  ++bins_[bin];
  ++samples_;
  ++run_samples_;
  if (overrun) ++overruns_;
  max_lateness_ns_ = std::max(max_lateness_ns_, late);
  min_run_ns_ = std::min(min_run_ns_, run_ns);
  max_run_ns_ = std::max(max_run_ns_, run_ns);
  sum_run_ns_ += run_ns;
}

double TimingStats::lateness_percentile_us(double p) const {
  if (samples_ == 0) return 0.0;
  const auto target = static_cast<std::uint64_t>(std::max(1.0, p / 100.0 * static_cast<double>(samples_) + 0.5));
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    acc += bins_[i];
    if (acc >= target) {
      double upper;
      if (i < kFineBins) upper = static_cast<double>(i + 1);
      else if (i < kFineBins + kCoarseBins) upper = kFineBins + static_cast<double>(i - kFineBins + 1) * 100.0;
      else upper = lateness_max_us();
      return std::min(upper, lateness_max_us());
    }
  }
  return lateness_max_us();
}

void TimingStats::merge(const TimingStats& o) {
  for (std::size_t i = 0; i < bins_.size(); ++i) bins_[i] += o.bins_[i];
  samples_ += o.samples_;
  run_samples_ += o.run_samples_;
  overruns_ += o.overruns_;
  skipped_ += o.skipped_;
  max_lateness_ns_ = std::max(max_lateness_ns_, o.max_lateness_ns_);
  min_run_ns_ = std::min(min_run_ns_, o.min_run_ns_);
  max_run_ns_ = std::max(max_run_ns_, o.max_run_ns_);
  sum_run_ns_ += o.sum_run_ns_;
}

}  // namespace spheres::exec
