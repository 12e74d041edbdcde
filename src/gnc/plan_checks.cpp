#include "spheres/sci/plan_checks.hpp"

#include <string>

#include "spheres/config/yaml_node.hpp"

namespace spheres::sci {
namespace {

using config::ConfigError;

std::string trimmed(double v) {
  std::string t = std::to_string(v);
  while (!t.empty() && t.back() == '0') t.pop_back();
  if (!t.empty() && t.back() == '.') t.pop_back();
  return t;
}
std::string seconds(double s) { return trimmed(s) + " s"; }
std::string metres(double m) { return trimmed(m) + " m"; }

// Bit k of the result: sphere k sends its state to `to` somewhere in its plan (a module marked
// shares_state whose "to" list holds `to`). A module the registry does not know (a plugin's, in
// a plan read without loading plugins) may send anything: it counts as a sender.
std::uint8_t state_senders(const Plan& plan, int to) {
  std::uint8_t bits = 0;
  for (const SpherePlan& s : plan.spheres())
    for (const TestPlan& t : s.tests)
      for (const ManeuverPlan& m : t.maneuvers)
        for (const ModuleSpec& spec : m.modules) {
          bool sends = !spec.info;
          if (spec.info && spec.info->shares_state && spec.params.has("to"))
            for (const int r : spec.params.integers("to")) sends = sends || r == to;
          if (sends && s.id >= 0 && s.id < 8) bits = static_cast<std::uint8_t>(bits | (1u << s.id));
        }
  return bits;
}

}  // namespace

void check_plan(const Plan& plan, const std::map<int, SphereWorld>& worlds) {
  for (const SpherePlan& s : plan.spheres()) {
    const auto w = worlds.find(s.id);
    if (w == worlds.end()) continue;
    PlanCheckContext c;
    c.sphere = s.id;
    c.control_period = 1.0 / s.init.control_frequency;
    c.volume_min = w->second.volume_min;
    c.volume_max = w->second.volume_max;
    c.radius = w->second.radius;
    c.planar = w->second.planar;
    c.state_senders = state_senders(plan, s.id);
    if (s.init.position) {
      // The estimate a test starts from (init_position) must be a place the sphere can be: its
      // shell inside the volume (z free on the lab table).
      const Vec3& p = *s.init.position;
      for (int k = 0; k < (c.planar ? 2 : 3); ++k) {
        const double lo = c.volume_min[k] + c.radius, hi = c.volume_max[k] - c.radius;
        if (p[k] < lo || p[k] > hi)
          throw ConfigError(s.init.position_location, s.init.position_key,
                            std::string(1, "xyz"[k]) + " = " + metres(p[k]) +
                                " puts the sphere outside the test volume: its centre must stay within " + trimmed(lo) +
                                ".." + metres(hi) + " (the volume less the shell radius " + metres(c.radius) + ")");
      }
    }
    for (const TestPlan& t : s.tests)
      for (const ManeuverPlan& m : t.maneuvers)
        for (const ModuleSpec& spec : m.modules) {
          if (!spec.info || !spec.info->check) continue;
          std::string why;
          try {
            why = spec.info->check(spec.params, c);
          } catch (const std::exception& e) {
            why = std::string("its plan check failed: ") + e.what();
          }
          if (!why.empty()) throw ConfigError(spec.location, "", "module '" + spec.name + "': " + why);
        }
  }
}

void check_ground_script(const Plan& plan, double duration_limit) {
  bool powered = false, begins = false;
  for (const GroundCommand& g : plan.ground()) {
    switch (g.cmd) {
      case GroundCommandType::PowerOn: powered = true; break;
      case GroundCommandType::PowerOff: powered = false; break;
      case GroundCommandType::BeginTest:
        if (!powered)
          throw ConfigError(g.location, "", "begin_test at " + seconds(g.at) +
                                                " while the spheres are off (no power_on before it): the test would never start");
        if (g.at >= duration_limit)
          throw ConfigError(g.location, "", "begin_test at " + seconds(g.at) + " is not before simulation.duration_limit (" +
                                                seconds(duration_limit) + "): the test would never start");
        begins = true;
        break;
      default: break;
    }
  }
  if (!begins)
    throw ConfigError(plan.ground_location(), "ground",
                      "the ground script begins no test (no begin_test): the run would fly nothing");
}

}  // namespace spheres::sci
