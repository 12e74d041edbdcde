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

class World {
 public:
  World(const Testbed& testbed, const std::vector<SphereSetup>& spheres);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  int size() const;
  const BodyState& state(int index) const;
  /// Gravity in the global frame ([0 0 −9.80665] in the lab, tilted; zero in the volume).
  Vec3 gravity() const;

  /// Adds a force (body frame) at a point (body frame, from the body origin) for the next step.
  void add_body_force(int index, const Vec3& force, const Vec3& point);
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
  void step(double dt);

  std::uint64_t contacts() const;  ///< contact points handled so far (walls and spheres)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spheres::plant
