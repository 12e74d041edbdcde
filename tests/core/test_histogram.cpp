// util::percentile_bin against the definition applied to the sorted samples themselves: the p-th
// percentile is the sample of rank max(1, round(p/100 · n)) (1-based), and its bin is the one the
// histogram must name.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "spheres/util/histogram.hpp"

using spheres::util::percentile_bin;

TEST_CASE("the percentile bin is the bin of the sample of that rank in the sorted samples", "[core][histogram]") {
  std::mt19937 rng(7);
  std::geometric_distribution<int> dist(0.05);
  for (int trial = 0; trial < 20; ++trial) {
    const std::size_t n = 1 + static_cast<std::size_t>(rng() % 3000);
    std::vector<int> samples(n);
    std::array<std::uint64_t, 200> counts{};
    for (auto& s : samples) {
      s = std::min(dist(rng), 199);
      ++counts[static_cast<std::size_t>(s)];
    }
    std::sort(samples.begin(), samples.end());
    for (double p : {0.0, 1.0, 50.0, 90.0, 99.0, 99.9, 100.0}) {
      const auto rank = static_cast<std::size_t>(std::max(1.0, std::floor(p / 100.0 * static_cast<double>(n) + 0.5)));
      INFO(n << " samples, p" << p << ", rank " << rank);
      REQUIRE(percentile_bin(counts.data(), counts.size(), n, p) == static_cast<std::size_t>(samples[rank - 1]));
    }
  }
}

TEST_CASE("the percentile bin says so when the rank lies beyond the bins or there are no samples", "[core][histogram]") {
  const std::array<std::uint64_t, 4> counts{2, 1, 0, 1};  // 4 samples in the bins, 6 beyond
  REQUIRE(percentile_bin(counts.data(), counts.size(), 10, 10.0) == 0);  // rank 1
  REQUIRE(percentile_bin(counts.data(), counts.size(), 10, 30.0) == 1);  // rank 3
  REQUIRE(percentile_bin(counts.data(), counts.size(), 10, 40.0) == 3);  // rank 4
  REQUIRE(percentile_bin(counts.data(), counts.size(), 10, 50.0) == 4);  // rank 5: overflowed
  REQUIRE(percentile_bin(counts.data(), counts.size(), 0, 50.0) == 4);
}
