// Timing statistics: percentiles from the histogram against a sorted reference.
#include <algorithm>
#include <vector>

#include <catch2/catch.hpp>

#include "../support/random.hpp"
#include "spheres/executive/timing_stats.hpp"

TEST_CASE("lateness percentiles and run-time figures", "[executive][timing]") {
  spheres::exec::TimingStats s;
  spheres::test::Random rnd(3);
  std::vector<double> lat;
  for (int i = 0; i < 20000; ++i) {
    double us = rnd.uniform(0, 200);
    if (i % 1000 == 0) us = rnd.uniform(5000, 40000);  // rare stalls
    lat.push_back(us);
    s.record(static_cast<std::int64_t>(us * 1000), 1000 + i % 7, i % 1000 == 0);
  }
  std::sort(lat.begin(), lat.end());
  auto ref = [&](double p) { return lat[static_cast<std::size_t>(p / 100 * static_cast<double>(lat.size() - 1))]; };
  REQUIRE(s.samples() == 20000);
  REQUIRE(s.overruns() == 20);
  REQUIRE(s.lateness_percentile_us(50) == Approx(ref(50)).margin(1.5));   // 1 µs bins below 1 ms
  REQUIRE(s.lateness_percentile_us(99) == Approx(ref(99)).margin(1.5));
  REQUIRE(s.lateness_percentile_us(99.95) == Approx(ref(99.95)).margin(101));  // 100 µs bins above 1 ms
  REQUIRE(s.lateness_max_us() == Approx(lat.back()).margin(0.01));
  REQUIRE(s.run_min_us() == Approx(1.0));
  REQUIRE(s.run_max_us() == Approx(1.006));
}

TEST_CASE("late percent and run-time percentiles against a sorted reference", "[executive][timing]") {
  spheres::exec::TimingStats s;
  spheres::test::Random rnd(11);
  std::vector<double> lat, run;
  for (int i = 0; i < 50000; ++i) {
    double us = rnd.uniform(0, 300);
    if (i % 400 == 0) us = rnd.uniform(1200, 60000);  // 0.25 % of jobs a stall past 1 ms
    const double run_us = i % 100 == 0 ? rnd.uniform(400, 900) : rnd.uniform(5, 40);
    lat.push_back(us);
    run.push_back(run_us);
    s.record(static_cast<std::int64_t>(us * 1000), static_cast<std::int64_t>(run_us * 1000), false);
  }
  const auto late = std::count_if(lat.begin(), lat.end(), [](double us) { return us >= 1000.0; });
  REQUIRE(s.late_percent(1000.0) == Approx(100.0 * static_cast<double>(late) / 50000.0));
  REQUIRE(s.late_percent(1000.0) == Approx(0.25));
  std::sort(run.begin(), run.end());
  auto ref = [&](double p) { return run[static_cast<std::size_t>(p / 100 * static_cast<double>(run.size() - 1))]; };
  REQUIRE(s.run_percentile_us(50) == Approx(ref(50)).margin(1.5));
  REQUIRE(s.run_percentile_us(99.5) == Approx(ref(99.5)).margin(1.5));
  REQUIRE(s.run_percentile_us(100) == Approx(run.back()).margin(0.01));
  // The histogram's bins add up to the jobs, with 1 µs bins below 1 ms and 100 µs bins above.
  std::uint64_t total = 0;
  for (int i = 0; i < spheres::exec::TimingStats::kBins; ++i) total += s.bin_count(i);
  REQUIRE(total == 50000);
  REQUIRE(spheres::exec::TimingStats::bin_lower_us(999) == 999.0);
  REQUIRE(spheres::exec::TimingStats::bin_lower_us(1001) == 1100.0);
}
