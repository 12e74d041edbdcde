// Template SCI plugin: one module, `bang_off_bang_position`, a controller (4.3.3) that drives each
// global axis to the target with full force or none — the time-optimal switching law of a double
// integrator with a dead band. Copy this folder, rename the module, keep the rules of 4.3
// (src/gnc/MODULES.md, installed as share/spheres/MODULES.md):
//   - derive from the base of the module's kind (here ControllerModule) and implement step();
//     the context lets you write only what the kind may (a controller: the control array);
//   - keep per-maneuver state in members and re-initialise it in reset() — the framework calls
//     it for every module when a maneuver starts (4.3.1), so the module is never "fragile";
//   - never allocate in step(); read parameters once, in the constructor;
//   - declare every parameter with its unit, range and a one-line doc: the table loader checks
//     values against it and reports file:line:column before anything flies.
#include <cmath>

#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/sci/plugin.hpp"

namespace {

using namespace spheres;
using namespace spheres::sci;

class BangOffBangPosition final : public ControllerModule {
 public:
  explicit BangOffBangPosition(const ParamValues& p)
      : fraction_(p.real("force_fraction")), deadband_(p.real("deadband")) {}

  void reset() override {}  // no per-maneuver state

  void step(ControllerContext& c) override {
    const VehicleModel& v = c.vehicle();
    // Largest pure force per axis (two thrusters, Table 2.4), a fraction of it used.
    const double force = fraction_ * gnc::axis_authority(v, v.thrust, v.center_of_mass).max_force.minCoeff();
    const double accel = force / v.mass;
    const State& e = c.error();  // target − state (find_error)
    Vec3 f = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      // Switching function of the double integrator: brake when the remaining distance equals
      // the stopping distance v²/(2a).
      const double s = e.position[k] + e.velocity[k] * std::fabs(e.velocity[k]) / (2.0 * accel);
      if (std::fabs(s) > deadband_) f[k] = s > 0.0 ? force : -force;
    }
    c.set_force(f);  // global frame; torque left to an attitude controller
  }

 private:
  double fraction_, deadband_;
};

void register_modules(Registry& registry) {
  registry.add(module_info<BangOffBangPosition>(
      "bang_off_bang_position", "full force toward the target or none, per global axis (time-optimal switching)",
      {ParamDecl::real("force_fraction", "", 0.0, 1.0, "fraction of the largest pure axis force to use", true),
       ParamDecl::real("deadband", "m", 0.0, 1.0, "no force while the switching function is within this")
           .with_default(0.01)}));
}

}  // namespace

// The one exported C function: checks the ABI version, then calls register_modules.
SPHERES_SCI_PLUGIN(register_modules)
