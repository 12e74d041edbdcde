// Rigid-body world of the plant: 1–3 spheres in ODE (double precision), zero-g in the test
// volume or planar on the 1-g lab table (docs/DESIGN.md §6). Sphere–sphere and sphere–wall contact.
// ODE types stay inside world.cpp.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "spheres/math/quaternion.hpp"
#include "spheres/model/state.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/plant/scenario.hpp"

namespace spheres::plant {

/// Truth of one sphere. Position and velocity are those of the body-frame origin (the geometric
/// centre, what PADS estimates), which differs from the centre of mass by center_of_mass.
struct BodyState {
  Vec3 position = Vec3::Zero();              ///< global [m]
  Vec3 velocity = Vec3::Zero();              ///< global [m/s]
  Quaternion attitude;                       ///< global → body (Θ)
  Vec3 rate = Vec3::Zero();                  ///< body [rad/s]
  Vec3 com_acceleration = Vec3::Zero();      ///< global, centre of mass, mean over the last step [m/s²]
  Vec3 angular_acceleration = Vec3::Zero();  ///< body, mean over the last step [rad/s²]
  Vec3 center_of_mass = Vec3::Zero();        ///< body frame, from the geometric centre, now [m]
  /// The 13-number state [r v q w] (Table B.1) of this body.
  State state() const {
    State s;
    s.position = position;
    s.velocity = velocity;
    s.attitude = attitude;
    s.rate = rate;
    return s;
  }
};

/// What a quiet stretch (free flight with no force or torque, see World::step) gives the IMU: its
/// integrals, handed over whole when it ends, and the state it ends in (imu_model.hpp).
struct QuietStretch {
  int steps = 0;                             ///< world steps it spans
  double seconds = 0.0;                      ///< its length [s]
  Vec3 rate_integral = Vec3::Zero();         ///< ∫ω dt, body [rad]
  Mat3 rate_outer_integral = Mat3::Zero();   ///< ∫ωωᵀ dt, body [rad²/s]
  Vec3 rate_change = Vec3::Zero();           ///< ω(end) − ω(start) = ∫ω̇ dt [rad/s]
  Quaternion end_attitude;                   ///< global → body, at its end
  Vec3 end_rate = Vec3::Zero();              ///< body, at its end [rad/s]
  Vec3 center_of_mass = Vec3::Zero();        ///< body frame, from the geometric centre (fixed over it) [m]
  /// ∫ Θ a_cm dt over its powered stretches (body frame; zero-g, so no gravity): a body-fixed
  /// thrust's specific force, constant in the body frame over each [m/s].
  Vec3 specific_force_integral = Vec3::Zero();
};

class World {
 public:
  World(const Testbed& testbed, const std::vector<SphereSetup>& spheres);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  int size() const;
  /// The body's truth at the current step. Inside a quiet stretch it is read from the stretch's span
  /// when first asked for (so call it from the thread that steps the world).
  const BodyState& state(int index) const;
  /// Gravity in the global frame ([0 0 −9.80665] in the lab, tilted; zero in the volume).
  Vec3 gravity() const;

  /// Adds a force (body frame) at a point (body frame, from the body origin) for the next step:
  /// add_body_wrench(index, force, point × force).
  void add_body_force(int index, const Vec3& force, const Vec3& point);
  /// Adds forces F_j at points p_j (body frame, from the body origin) for the next step, given as
  /// their sum `force` = Σ F_j and their moment about the body origin `moment` = Σ p_j × F_j: the
  /// world shifts the moment to the centre of mass c (Σ (p_j − c) × F_j = moment − c × force).
  /// A free body flies it fixed in the body frame over the step (the thrusters turn with it:
  /// powered_flight_step); a body in ODE gets it turned into the global frame at the step's start.
  void add_body_wrench(int index, const Vec3& force, const Vec3& moment);
  /// Replaces mass and inertia (about the centre of mass, body axes), e.g. as propellant is used;
  /// the centre of mass stays where it is.
  void set_mass_properties(int index, double mass, const Mat3& inertia);
  /// The same with a new centre of mass (body frame, from the geometric centre). The geometric
  /// centre's position and velocity, the attitude and the rate are unchanged: ODE's body frame
  /// (which must sit at the centre of mass) moves to the new centre. On the lab table only the
  /// in-plane part of a move matters (Plane2D holds the centre of mass at the table's height) and
  /// the body-z component is ignored.
  void set_mass_properties(int index, double mass, const Mat3& inertia, const Vec3& center_of_mass);
  /// Advances by dt: contacts, lab friction, ODE step, then the truth states.
  ///
  /// Quiet stretches: a body in the zero-g volume that gets no force or torque in a step and has
  /// nothing near it starts a stretch of up to kMaxQuietSteps steps of the same dt. A *powered*
  /// stretch is the same under a body wrench that the plant says stays as it is (plan_powered):
  /// a thruster pulse's steady part; every step of it must bring that very wrench (bit for bit),
  /// or the stretch ends there. Its end is
  /// integrated at once (one fourth-order Runge–Kutta step over the stretch) and the steps in
  /// between are read from it (QuietSpan): the truth of every step is there, without a rotation to
  /// integrate per step. A force, a contact, a new mass or a different dt ends a stretch early: it is
  /// then integrated to the current step, so the trajectory depends only on when such events come,
  /// never on who reads the states (same seed, same bytes).
  void step(double dt);
  static constexpr int kMaxQuietSteps = 10;
  /// For the body's next quiet stretch: whether it may start one (false: every step is integrated
  /// alone) and the world step by which it must end (the IMU's next sample, whose integrals a
  /// stretch must not straddle; a step already passed puts no limit). Until set: allowed, no limit.
  void plan_quiet(int index, bool allowed, std::int64_t end_by_step);
  /// For the body's next powered stretch: the wrench given for this step will be given again for
  /// every step before `steady_until_step` (exclusive) unless a command comes meanwhile (which
  /// ends the stretch where the wrench changes). Until set, or at or before the current step: no
  /// powered stretch starts.
  void plan_powered(int index, std::int64_t steady_until_step);
  /// True when the last step was part of a quiet stretch: its share of the IMU's integrals comes
  /// with take_quiet when the stretch ends, not from its state.
  bool stepped_quietly(int index) const;
  /// The body's geometric centre now, within `slack` [m]: exact (slack 0) unless inside a quiet
  /// stretch, where it is the centre of mass (which moves exactly) and slack is |com|. Reads no state.
  Vec3 centre_bound(int index, double& slack) const;
  /// True when the body's centre is known to be farther than its radius + 2 mm from every wall at
  /// this step without a test (inside the contact window of a free body: opened after a test
  /// found it clear, for as long as its centre of mass cannot close the gap at the velocity it had
  /// then plus the acceleration of the thrusters' force it had then).
  bool clear_of_walls(int index) const;
  /// True while a quiet stretch is in progress (begun, its planned end not reached).
  bool in_quiet_stretch(int index) const;
  /// True while a powered one is (a quiet stretch flown under the body wrench it began with).
  bool in_powered_stretch(int index) const;
  /// The quiet stretches that ended since the last call (summed), false if none.
  bool take_quiet(int index, QuietStretch& out);
  /// Steps of dt ahead in which no contact test runs (every body free of ODE and inside its wall
  /// and pair windows) and after each of which clear_of_walls() still holds for every body: a
  /// caller that watches the walls need not look during them. 0 on the lab table (ODE's bodies).
  std::int64_t untested_steps(double dt) const;
  /// Steps of dt ahead that are the inside of every body's quiet stretch (none starts or ends
  /// in them) and untested: step() would only count them. coast(n) does that for n of them. A
  /// powered stretch counts only with wrenches_as_planned: the caller vouches that each of those
  /// steps would have brought the body the wrench the stretch was planned with, bit for bit (the
  /// plant's busy spans in a pulse's steady part), and adds none.
  std::int64_t coast_steps(double dt, bool wrenches_as_planned = false) const;
  void coast(std::int64_t n, double dt, bool wrenches_as_planned = false);

  std::uint64_t contacts() const;  ///< contact points handled so far (walls and spheres)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spheres::plant
