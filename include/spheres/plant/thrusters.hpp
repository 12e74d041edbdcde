// The propulsion hardware of one sphere (Section 2.2): twelve solenoid valves with actuation
// delay τ and a sub-millisecond rise, per-thruster force scatter, propellant accounting, and
// injected faults. Force profile of thruster j while its valve is open since t_o:
//   0 until t_o + τ − rise/2, then a linear rise over rise_time to φ_j (half-way at t_o + τ, so τ
//   is the effective delay of Eq. 2.3 read off Fig. 2-2);
// after the valve closes at t_c the force decays linearly over valve_fall_time from its level
// at t_c. A valve closed before τ has elapsed never produces force (Eq. 2.3, u < τ).
// Propellant: each newton-second uses 1/(Isp g0) kg of CO₂, taken from the tank (2.1.1), so the
// mass properties follow the tank model (vehicle.hpp, spheres::mass_properties).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "spheres/math/types.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/plant/hardware_model.hpp"
#include "spheres/plant/scenario.hpp"

namespace spheres::plant {

class ThrusterBank {
 public:
  /// `scatter` holds the per-thruster relative force errors drawn by the plant (φ_j = φ (1 + e_j));
  /// `hardware` gives the valve fall time.
  ThrusterBank(const VehicleModel& vehicle, const HardwareModel& hardware,
               const std::array<double, kThrusterCount>& scatter, std::vector<ThrusterFault> faults);

  /// Commands the valves at time t [s] (bit i = thruster i+1). Faults override the command.
  void command(std::uint16_t open_mask, double t);
  /// Mean force of each thruster over [t0, t1] [N], exact for the piecewise-linear profile.
  /// Also accumulates valve-open time, impulse and propellant over the interval. False when every
  /// valve was closed with its thrust gone (all forces zero, nothing computed).
  bool forces(double t0, double t1, std::array<double, kThrusterCount>& out);
  /// The plant's quiet spans (Plant::quiet_ms): with no command, forces() over a step starting
  /// at t0 returns false and changes nothing for every t0 in [t, quiet_until(t)): every valve
  /// closed, its thrust gone, and no fault yet to act (one that acts at f.at may open a valve).
  /// Returns t when the next step is not quiet; +infinity when none will be.
  double quiet_until(double t) const;
  /// The plant's powered stretches (World::plan_powered): with no command, forces() over a step
  /// starting at any t0 in [t, steady_until(t)) gives the same thrusts, bit for bit, as over one
  /// starting at t: a valve is open, every open one fully up, no closed one's thrust still falling,
  /// propellant left (the step the tank runs dry pushes less: the world sees the change), no fault
  /// due. t itself when that is not so.
  double steady_until(double t) const;
  /// True when the last forces() gave the same thrusts as the one before it, bit for bit (the
  /// steady part of a pulse): the plant reuses the wrench it made of them.
  bool forces_repeated() const { return repeated_; }
  /// The plant's busy spans (Plant::step_busy): of the next n steps [t_k, t_k + step], t_k =
  /// (first + k)·step, how many in a row forces() would repeat the last thrusts in (the caller
  /// checks forces_repeated() and steady_until) with the tank not running dry and
  /// propellant_used() − since staying within `every` after each (the plant's mass updates).
  std::int64_t repeated_steps(std::int64_t first, double step, std::int64_t n, double since, double every) const;
  /// forces(t0, t1, out) where it would repeat the last thrusts (repeated_steps) or push nothing
  /// (quiet_until): the same valve-open time, impulse and propellant, bit for bit, without
  /// handing out the thrusts (the caller's wrench stays the last one).
  void coast_step(double t0, double t1);

  std::uint16_t valve_mask() const { return valves_; }
  double valve_open_seconds(int id) const { return open_seconds_[static_cast<std::size_t>(id - 1)]; }
  double total_valve_open_seconds() const;
  double impulse(int id) const { return impulse_[static_cast<std::size_t>(id - 1)]; }   ///< [N s]
  double propellant_used() const { return propellant_used_; }                          ///< [kg]
  double propellant_remaining() const;                                                  ///< [kg]
  /// When the tank ran dry [s]; negative while there is propellant. From then on no valve opens
  /// (an empty tank pushes nothing) and valve-open time no longer grows.
  double empty_at() const { return empty_at_; }
  /// A full tank at time t: no propellant used, not empty, and the valves as commanded push again.
  /// The crew's tank replacement between tests (M. O. Hilstad, MIT S.M. thesis, 2002, 4.3; the
  /// flight software's tankTime "is reset to zero upon tank replacement", B.2.3).
  void replace_tank(double t);
  double thrust(int id) const { return phi_[static_cast<std::size_t>(id - 1)]; }          ///< φ_j [N]
  /// Mass properties now. The propellant leaves from the tank (vehicle.propellant.tank, a cylinder
  /// it fills uniformly), not from the whole sphere: mass = dry + what is left, the centre of mass
  /// is the mass-weighted mean of the dry part's and the tank's, and the inertia about it is the
  /// dry inertia plus the remaining propellant cylinder's, both moved there by the parallel-axis
  /// theorem (spheres::mass_properties). Full tank: exactly the vehicle file's values.
  MassProperties mass_properties() const;
  double mass() const;            ///< [kg]
  Vec3 center_of_mass() const;    ///< body frame, from the geometric centre [m]
  Mat3 inertia() const;           ///< about center_of_mass(), body axes [kg m²]

 private:
  double rise_start(std::size_t j) const;       // when the force of an open valve starts to rise
  double level(int j, double t) const;          // force / φ_j at time t (faults excluded)
  double level_integral(int j, double t0, double t1) const;  // ∫ level dt
  void apply_faults(double t);

  const VehicleModel& vehicle_;
  double valve_fall_time_ = 0.0;    // [s] (hardware model)
  double empty_at_ = -1.0;          // [s] when the tank ran dry; < 0: not yet
  std::array<double, kThrusterCount> phi_{};
  std::vector<ThrusterFault> faults_;
  std::uint16_t commanded_ = 0;     // what the flight computer asked for
  std::uint16_t valves_ = 0;        // what the valves do (faults applied)
  std::array<double, kThrusterCount> opened_at_{};   // t_o of the current/last opening
  std::array<double, kThrusterCount> closed_at_{};   // t_c of the last closing (< t_o while open)
  double faults_applied_at_ = -1e300;                // the latest t apply_faults ran for
  double last_close_ = -1e300;                       // the latest of closed_at_: all idle after it + fall
  std::array<double, kThrusterCount> level_at_close_{};
  std::array<double, kThrusterCount> weak_factor_{};
  std::array<double, kThrusterCount> open_seconds_{};
  std::array<double, kThrusterCount> impulse_{};
  double propellant_used_ = 0.0;
  double mass_flow_per_newton_ = 0.0;  // 1 / (Isp g0)
  // The steady part of a pulse: since the forces() that set `steady_`, every open valve has been
  // fully up and no closed one's thrust falling, so each step's thrusts are steady_out_ (φ·weak
  // or 0) and need no level integral. apply_faults clears it when the valves or a weak factor
  // change (a command, a fault, an empty tank).
  bool steady_ = false, repeated_ = false;
  std::array<double, kThrusterCount> steady_out_{};
  double steady_total_ = 0.0;
  bool fully_up(double t) const;  // every open valve up, no tail, at t (valves open)
  double next_fault() const;      // when the first fault not yet applied acts; +infinity: none
};

}  // namespace spheres::plant
