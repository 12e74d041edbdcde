// Pulse modulation of Section 2.2: one test per branch of Eqs. 2.3–2.5, the held-open case, the
// minimum pulse, integer milliseconds, and the round trip force → on-time → force.
#include <catch2/catch.hpp>

#include "spheres/gnc/pulse_modulation.hpp"

using namespace spheres::gnc;

namespace {
constexpr double kPhi = 0.1;  // φ [N]
PulseModulation pm(double p = 0.2, double tau = 0.005, double f0 = 0.0, int min_ms = 0) {
  return PulseModulation{p, tau, f0, min_ms};
}
}  // namespace

TEST_CASE("Eq. 2.3: on-time to equivalent force, each branch", "[gnc][pwm]") {
  const auto m = pm();
  // u ≥ p: φ (p − τ)/p
  REQUIRE(equivalent_force(0.2, kPhi, m) == Approx(kPhi * 0.195 / 0.2));
  REQUIRE(equivalent_force(0.5, kPhi, m) == Approx(kPhi * 0.195 / 0.2));
  // τ < u < p: φ (u − τ)/p
  REQUIRE(equivalent_force(0.05, kPhi, m) == Approx(kPhi * 0.045 / 0.2));
  REQUIRE(equivalent_force(0.006, kPhi, m) == Approx(kPhi * 0.001 / 0.2));
  // 0 < u < τ: the valve never opens
  REQUIRE(equivalent_force(0.004, kPhi, m) == 0.0);
  REQUIRE(equivalent_force(0.0, kPhi, m) == 0.0);
}

TEST_CASE("a thruster held open through the previous period has τ = 0", "[gnc][pwm]") {
  const auto m = pm();
  REQUIRE(equivalent_force(0.2, kPhi, m, true) == Approx(kPhi));            // full φ, no (p−τ)/p loss
  REQUIRE(equivalent_force(0.05, kPhi, m, true) == Approx(kPhi * 0.25));    // φ u/p
  REQUIRE(equivalent_force(0.003, kPhi, m, true) == Approx(kPhi * 0.015));  // even below τ
  REQUIRE(on_time(0.5 * kPhi, kPhi, m, true) == Approx(0.1));               // f p/φ, no τ added
  REQUIRE(on_time(0.99 * kPhi, kPhi, m, true) == Approx(0.198));            // the delayed limit no longer saturates
  REQUIRE(on_time(kPhi, kPhi, m, true) == Approx(0.2));
}

TEST_CASE("Eqs. 2.4/2.5: force to on-time, each branch", "[gnc][pwm]") {
  const auto m = pm(0.2, 0.005, 0.01);
  const double fmax = kPhi * (0.2 - 0.005) / 0.2;
  // f ≥ φ (p − τ)/p: saturate at p
  REQUIRE(on_time(fmax, kPhi, m) == Approx(0.2));
  REQUIRE(on_time(3 * kPhi, kPhi, m) == Approx(0.2));
  // f₀ < f < φ (p − τ)/p: f p/φ + τ
  REQUIRE(on_time(0.05, kPhi, m) == Approx(0.05 / kPhi * 0.2 + 0.005));
  REQUIRE(on_time(0.0101, kPhi, m) == Approx(0.0101 / kPhi * 0.2 + 0.005));
  // f < f₀ (and f = f₀, f = 0, negative or NaN commands): no pulse
  REQUIRE(on_time(0.0099, kPhi, m) == 0.0);
  REQUIRE(on_time(0.01, kPhi, m) == 0.0);
  REQUIRE(on_time(0.0, kPhi, m) == 0.0);
  REQUIRE(on_time(-0.05, kPhi, m) == 0.0);
  REQUIRE(on_time(std::nan(""), kPhi, m) == 0.0);
  // Eq. 2.4 (no deadband): any positive force gives at least τ, the bang-bang case of Section 2.2.
  REQUIRE(on_time(1e-6, kPhi, pm()) == Approx(0.005).epsilon(1e-3));
}

TEST_CASE("integer milliseconds: rounding, saturation at p, minimum pulse", "[gnc][pwm]") {
  const auto m = pm(0.1, 0.005, 0.0, 15);  // 10 Hz control, 15 ms minimum pulse
  REQUIRE(period_ms(m) == 100);
  REQUIRE(on_time_ms(0.05, kPhi, m) == 55);     // 0.05/0.1·100 ms + 5 ms
  REQUIRE(on_time_ms(0.0503, kPhi, m) == 55);   // 55.3 ms rounds down
  REQUIRE(on_time_ms(0.0508, kPhi, m) == 56);   // 55.8 ms rounds up
  REQUIRE(on_time_ms(0.2, kPhi, m) == 100);     // saturated at the period
  REQUIRE(on_time_ms(0.006, kPhi, m) == 0);     // 11 ms < 15 ms minimum pulse
  REQUIRE(on_time_ms(0.0051, kPhi, m) == 0);    // 10.1 ms
  REQUIRE(on_time_ms(0.0101, kPhi, m) == 15);   // 15.1 ms ≥ 15 ms: fires
  // A period that is not whole milliseconds (3 Hz) saturates at its whole milliseconds.
  REQUIRE(period_ms(pm(1.0 / 3.0)) == 333);
  REQUIRE(on_time_ms(kPhi, kPhi, pm(1.0 / 3.0)) == 333);
}

TEST_CASE("round trip force → on-time → force", "[gnc][pwm]") {
  const auto m = pm(0.1, 0.005);
  const double fmax = kPhi * (0.1 - 0.005) / 0.1;
  for (int i = 1; i < 200; ++i) {
    const double f = fmax * i / 200.0;
    // Continuous on-times invert Eq. 2.3 exactly in the linear range.
    REQUIRE(equivalent_force(on_time(f, kPhi, m), kPhi, m) == Approx(f).epsilon(1e-12));
    // Whole milliseconds are within half a millisecond of impulse: |Δf| ≤ φ · 0.5 ms / p.
    const double f_ms = equivalent_force(on_time_ms(f, kPhi, m) / 1000.0, kPhi, m);
    REQUIRE(std::fabs(f_ms - f) <= kPhi * 0.0005 / 0.1 + 1e-15);
  }
  // Beyond the linear range the round trip saturates at the largest equivalent force.
  REQUIRE(equivalent_force(on_time(2 * kPhi, kPhi, m), kPhi, m) == Approx(fmax));
}
