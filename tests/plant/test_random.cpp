// The plant's random streams (random.hpp): the normals they draw, checked against the normal
// distribution's own functions (std::erfc), not against the generator's code.
#include <algorithm>
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "spheres/plant/random.hpp"

using namespace spheres::plant;

namespace {

double phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }  // standard normal CDF

}  // namespace

TEST_CASE("normal() draws the standard normal: moments, the whole CDF and the tails", "[plant][random]") {
  RandomStream rng(2026, 7);
  const int n = 2000000;
  std::vector<double> x(static_cast<std::size_t>(n));
  double s1 = 0.0, s2 = 0.0, s3 = 0.0, s4 = 0.0;
  const double r = 3.0;
  int beyond_r = 0, beyond_4 = 0;
  for (double& xi : x) {
    xi = rng.normal();
    s1 += xi;
    s2 += xi * xi;
    s3 += xi * xi * xi;
    s4 += xi * xi * xi * xi;
    if (std::fabs(xi) > r) ++beyond_r;
    if (std::fabs(xi) > 4.0) ++beyond_4;
  }
  const double dn = n;
  // Each moment within 5 standard errors of the normal's: mean 0, variance 1, skewness 0, kurtosis 3.
  CHECK(std::fabs(s1 / dn) < 5.0 / std::sqrt(dn));
  CHECK(std::fabs(s2 / dn - 1.0) < 5.0 * std::sqrt(2.0 / dn));
  CHECK(std::fabs(s3 / dn) < 5.0 * std::sqrt(15.0 / dn));
  CHECK(std::fabs(s4 / dn - 3.0) < 5.0 * std::sqrt(96.0 / dn));
  // The tails: |x| > 3 (2 Q(3) = 2.7e-3) and |x| > 4 (6.3e-5), each within 5 sigma of its
  // binomial count.
  for (const auto& [count, p] : {std::pair{beyond_r, std::erfc(r / std::sqrt(2.0))},
                                 std::pair{beyond_4, std::erfc(4.0 / std::sqrt(2.0))}}) {
    INFO("expected " << dn * p << ", drew " << count);
    CHECK(std::fabs(count - dn * p) < 5.0 * std::sqrt(dn * p));
  }
  // Kolmogorov-Smirnov against Phi: D below the 0.1 % critical value 1.95 / sqrt(n).
  std::sort(x.begin(), x.end());
  double d = 0.0;
  for (int i = 0; i < n; ++i) {
    const double F = phi(x[static_cast<std::size_t>(i)]);
    d = std::max({d, std::fabs(F - i / dn), std::fabs((i + 1) / dn - F)});
  }
  INFO("KS D = " << d);
  CHECK(d < 1.95 / std::sqrt(dn));
  // Symmetric: as many below as above zero, within 5 sigma.
  const auto negative = std::lower_bound(x.begin(), x.end(), 0.0) - x.begin();
  CHECK(std::fabs(static_cast<double>(negative) - 0.5 * dn) < 5.0 * 0.5 * std::sqrt(dn));
}

TEST_CASE("a stream is its seed's: the same seed and stream give the same normals, another stream others",
          "[plant][random]") {
  RandomStream a(11, 3), b(11, 3), c(11, 4), d(12, 3);
  int same_c = 0, same_d = 0;
  for (int i = 0; i < 10000; ++i) {
    const double x = a.normal();
    REQUIRE(x == b.normal());
    if (x == c.normal()) ++same_c;
    if (x == d.normal()) ++same_d;
  }
  REQUIRE(same_c == 0);
  REQUIRE(same_d == 0);
  // normal(sigma) scales the same draw.
  RandomStream e(5, 1), f(5, 1);
  for (int i = 0; i < 100; ++i) REQUIRE(e.normal(0.25) == 0.25 * f.normal());
}
