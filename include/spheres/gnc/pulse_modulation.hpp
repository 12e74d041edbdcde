// Thruster pulse-width modulation (Section 2.2). One modulation period p, solenoid delay τ,
// steady thrust φ. Eq. 2.3: on-time → equivalent force; Eqs. 2.4/2.5: force → on-time.
#pragma once

namespace spheres::gnc {

struct PulseModulation {
  double period = 0.1;          ///< p [s], normally the control period (1 / controlFrequency)
  double delay = 0.005;         ///< τ [s], solenoid actuation delay
  double force_deadband = 0.0;  ///< f₀ [N] (Eq. 2.5): commanded forces ≤ f₀ give no pulse
  int min_pulse_ms = 0;         ///< on-time deadband: pulses shorter than this are dropped
};

/// Eq. 2.3. The equivalent force over one period of on-time u [s] for a thruster of thrust φ [N].
/// `held_open`: the valve stayed open through the whole previous period, so τ = 0 for this one.
double equivalent_force(double on_time, double thrust, const PulseModulation& pm, bool held_open = false);

/// Eqs. 2.4/2.5. The on-time [s] that yields commanded force f (≥ 0) on average over one period:
/// p when f ≥ φ(p−τ)/p, f p/φ + τ when f₀ < f below that, 0 when f ≤ f₀. Ignores min_pulse_ms.
double on_time(double force, double thrust, const PulseModulation& pm, bool held_open = false);

/// The same as integer milliseconds (1 kHz propulsion resolution), rounded to nearest, saturated at
/// the period's whole milliseconds, and zero when shorter than min_pulse_ms.
int on_time_ms(double force, double thrust, const PulseModulation& pm, bool held_open = false);

/// Whole milliseconds in the period (the saturated on-time).
int period_ms(const PulseModulation& pm);

}  // namespace spheres::gnc
