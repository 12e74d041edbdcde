#include "spheres/executive/timing_stats.hpp"

#include <algorithm>

#include "spheres/util/histogram.hpp"

namespace spheres::exec {

std::size_t TimingStats::bin_of(std::int64_t ns) {
  const std::int64_t us = std::max<std::int64_t>(0, ns) / 1000;
  if (us < kFineBins) return static_cast<std::size_t>(us);
  if (us < kFineBins + static_cast<std::int64_t>(kCoarseBins) * 100) return static_cast<std::size_t>(kFineBins + (us - kFineBins) / 100);
  return kFineBins + kCoarseBins;
}

double TimingStats::bin_lower_us(int i) {
  if (i < kFineBins) return static_cast<double>(i);
  return kFineBins + static_cast<double>(i - kFineBins) * 100.0;
}

void TimingStats::record(std::int64_t lateness_ns, std::int64_t run_ns, bool overrun) {
  const std::int64_t late = std::max<std::int64_t>(0, lateness_ns);
  ++bins_[bin_of(late)];
  ++run_bins_[bin_of(run_ns)];
  ++samples_;
  ++run_samples_;
  if (overrun) ++overruns_;
  max_lateness_ns_ = std::max(max_lateness_ns_, late);
  min_run_ns_ = std::min(min_run_ns_, run_ns);
  max_run_ns_ = std::max(max_run_ns_, run_ns);
  sum_run_ns_ += run_ns;
}

double TimingStats::percentile(const std::array<std::uint64_t, kFineBins + kCoarseBins + 1>& bins, std::uint64_t n,
                               double p, double max_us) {
  if (n == 0) return 0.0;
  const std::size_t i = util::percentile_bin(bins.data(), bins.size(), n, p);
  if (i >= kFineBins + kCoarseBins) return max_us;  // the overflow bin, or beyond the bins
  return std::min(bin_lower_us(static_cast<int>(i + 1)), max_us);  // the bin's upper edge
}

double TimingStats::lateness_percentile_us(double p) const { return percentile(bins_, samples_, p, lateness_max_us()); }

double TimingStats::run_percentile_us(double p) const { return percentile(run_bins_, run_samples_, p, run_max_us()); }

double TimingStats::late_percent(double threshold_us) const {
  if (samples_ == 0) return 0.0;
  std::uint64_t late = 0;
  for (int i = 0; i < kBins; ++i)
    if (bin_lower_us(i) >= threshold_us) late += bins_[static_cast<std::size_t>(i)];
  return 100.0 * static_cast<double>(late) / static_cast<double>(samples_);
}

void TimingStats::merge(const TimingStats& o) {
  for (std::size_t i = 0; i < bins_.size(); ++i) bins_[i] += o.bins_[i];
  for (std::size_t i = 0; i < run_bins_.size(); ++i) run_bins_[i] += o.run_bins_[i];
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
