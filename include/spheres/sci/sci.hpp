// The Standard Control Interface (Ch. 4.3–4.5, App. B.3) in one include.
#pragma once

#include "spheres/sci/module.hpp"
#include "spheres/sci/params.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/plugin_boundary.hpp"
#include "spheres/sci/plugin_policy.hpp"
#include "spheres/sci/registry.hpp"
#include "spheres/sci/runner.hpp"
#include "spheres/sci/types.hpp"
