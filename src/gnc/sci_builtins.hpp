// Private to spheres_gnc: the built-in SCI modules are registered in two groups.
#pragma once

#include "spheres/sci/registry.hpp"
#include "spheres/math/constants.hpp"

namespace spheres::sci::builtin {

void register_motion_modules(Registry& r);  // sci_modules_motion.cpp: commands, controllers, mixer
void register_flow_modules(Registry& r);    // sci_modules_flow.cpp: terminators, flow control, multi-type, telemetry

constexpr double kTwoPi = 6.283185307179586476925286766559;

}  // namespace spheres::sci::builtin
