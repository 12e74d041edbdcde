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
