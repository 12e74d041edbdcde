// Checks of a loaded plan against what the table loader alone cannot know: the room, the vehicle,
// the run's duration limit. load_table() checks each value against its declared range; these
// refuse values that are each in range but cannot be flown here — a target outside the test
// volume, a circle wider than the room, a period shorter than a control step, a follower whose
// leader never sends it anything, a ground script that begins no test. Every problem is a
// config::ConfigError at the module's (or ground command's) table location, before anything flies.
#pragma once

#include <map>

#include "spheres/math/types.hpp"
#include "spheres/sci/plan.hpp"

namespace spheres::sci {

/// The room and the vehicle of one sphere, as its flight software knows them (nominal).
struct SphereWorld {
  Vec3 volume_min = Vec3::Zero();
  Vec3 volume_max = Vec3::Zero();
  double radius = 0.0;  ///< shell radius [m]
  bool planar = false;  ///< lab table: z is not flown
};

/// Runs every module's ModuleInfo::check (with the sphere's world and control period, and which
/// spheres send it their state) and checks the table's init positions. Throws config::ConfigError.
void check_plan(const Plan& plan, const std::map<int, SphereWorld>& worlds);

/// A scripted run's ground script: it begins at least one test, every begin_test comes while the
/// spheres are powered (a power_on before it and no power_off between) and before
/// `duration_limit` [s]. Not for a table flown from sphere_ctl's interactive panel, whose commands
/// are typed. Throws config::ConfigError.
void check_ground_script(const Plan& plan, double duration_limit);

}  // namespace spheres::sci
