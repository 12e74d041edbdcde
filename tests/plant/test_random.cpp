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

TEST_CASE("the ziggurat's layers all hold the same area, the top one included, so R is the 256-layer root",
          "[plant][random]") {
  // The table is built by recursion from R downwards; only the right R makes the last layer, which
  // the recursion does not set, come out with the same area. Areas computed here from the density.
  const ZigguratTable& z = ZigguratTable::instance();
  auto pdf = [](double v) { return std::exp(-0.5 * v * v); };
  const double tail = std::sqrt(std::acos(-1.0) / 2.0) * std::erfc(ZigguratTable::kR / std::sqrt(2.0));
  CHECK(z.x[0] * pdf(ZigguratTable::kR) == Approx(ZigguratTable::kR * pdf(ZigguratTable::kR) + tail).epsilon(1e-14));
  for (std::size_t i = 1; i < ZigguratTable::kLayers; ++i) {
    INFO("layer " << i);
    REQUIRE(z.x[i] > z.x[i + 1]);
    CHECK(z.x[i] * (pdf(z.x[i + 1]) - pdf(z.x[i])) == Approx(z.area).epsilon(1e-9));
  }
  // The layers cover the density with room to spare (the wedges above the curve): more than the
  // area under f, √(2π)/2 for one side, but under 1 % more.
  const double under_f = std::sqrt(2.0 * std::acos(-1.0)) / 2.0;
  CHECK(256.0 * z.area > under_f);
  CHECK(256.0 * z.area < 1.01 * under_f);
}

TEST_CASE("normal() has the right density in every layer of its ziggurat and beyond R (chi-square)",
          "[plant][random]") {
  // Bins: the ziggurat's own edges on each side (a wrong wedge or core test shows in its layer's
  // bins) and the tail beyond R; expected counts from Phi. 512 bins, 8 M draws.
  const ZigguratTable& z = ZigguratTable::instance();
  std::vector<double> edges;  // increasing, positive: x[255] ... x[1] = R
  for (std::size_t i = ZigguratTable::kLayers - 1; i >= 1; --i) edges.push_back(z.x[i]);
  const std::size_t half = edges.size() + 1;  // bins per side: [0, x255), ..., [x2, R), [R, inf)
  std::vector<double> count(2 * half, 0.0);
  RandomStream rng(77, 1);
  const int n = 8000000;
  double tail_n = 0.0, tail_sum = 0.0, tail_sum2 = 0.0;  // the draws beyond R: count, excess, excess²
  for (int k = 0; k < n; ++k) {
    const double v = rng.normal();
    const auto b = static_cast<std::size_t>(std::upper_bound(edges.begin(), edges.end(), std::fabs(v)) - edges.begin());
    count[(v < 0.0 ? half : 0) + b] += 1.0;
    if (std::fabs(v) >= ZigguratTable::kR) {
      ++tail_n;
      tail_sum += std::fabs(v) - ZigguratTable::kR;
      tail_sum2 += (std::fabs(v) - ZigguratTable::kR) * (std::fabs(v) - ZigguratTable::kR);
    }
  }
  double chi2 = 0.0;
  double lo = 0.0;
  for (std::size_t b = 0; b < half; ++b) {
    const double hi = b < edges.size() ? edges[b] : INFINITY;
    const double p = phi(hi) - phi(lo);
    for (std::size_t side : {std::size_t{0}, half}) {
      const double e = n * p;
      chi2 += (count[side + b] - e) * (count[side + b] - e) / e;
    }
    lo = hi;
  }
  // 511 degrees of freedom: mean 511, sd 32; the 0.1 % critical value is about 614.
  INFO("chi-square " << chi2);
  CHECK(chi2 < 614.0);
  // Beyond R (the base layer's tail draws): X − R given X > R has mean φ(R)/Q(R) − R, the normal's
  // mean residual life; the draws' mean excess within 5 standard errors of it.
  const double R = ZigguratTable::kR;
  const double q = 0.5 * std::erfc(R / std::sqrt(2.0));
  const double mean_excess = std::exp(-0.5 * R * R) / std::sqrt(2.0 * std::acos(-1.0)) / q - R;
  const double m = tail_sum / tail_n;
  const double se = std::sqrt((tail_sum2 / tail_n - m * m) / tail_n);
  INFO("beyond R: " << tail_n << " draws, mean excess " << m << " against " << mean_excess << " (se " << se << ")");
  CHECK(std::fabs(m - mean_excess) < 5.0 * se);
  CHECK(std::fabs(tail_n - 2.0 * q * n) < 5.0 * std::sqrt(2.0 * q * n));
}
