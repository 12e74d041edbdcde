#include "spheres/gnc/pulse_modulation.hpp"

#include <cmath>

namespace spheres::gnc {
namespace {
double effective_delay(const PulseModulation& pm, bool held_open) { return held_open ? 0.0 : pm.delay; }
}  // namespace

double equivalent_force(double u, double thrust, const PulseModulation& pm, bool held_open) {
  const double p = pm.period;
  const double tau = effective_delay(pm, held_open);
  if (u >= p) return thrust * (p - tau) / p;     // saturated: open the whole period
  if (u > tau) return thrust * (u - tau) / p;    // linear range
  return 0.0;                                     // shorter than the delay: the valve never opens
}

double on_time(double f, double thrust, const PulseModulation& pm, bool held_open) {
  const double p = pm.period;
  const double tau = effective_delay(pm, held_open);
  if (!(f > pm.force_deadband) || !(f > 0.0)) return 0.0;   // Eq. 2.5 third branch (and Eq. 2.4's f = 0)
  if (f >= thrust * (p - tau) / p) return p;                 // saturation
  return f / thrust * p + tau;                               // linear range
}

int period_ms(const PulseModulation& pm) { return static_cast<int>(std::floor(pm.period * 1000.0 + 1e-9)); }

int on_time_ms(double f, double thrust, const PulseModulation& pm, bool held_open) {
  const double u = on_time(f, thrust, pm, held_open);
  int ms = static_cast<int>(std::lround(u * 1000.0));
  const int pms = period_ms(pm);
  if (ms > pms) ms = pms;
  if (ms < pm.min_pulse_ms) ms = 0;
  return ms;
}

}  // namespace spheres::gnc
