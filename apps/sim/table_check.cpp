#include "table_check.hpp"

#include "simulation.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/estimation/pads_config.hpp"
#include "spheres/executive/flight_software.hpp"
#include "spheres/plant/scenario.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plan_checks.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/registry.hpp"

namespace spheres::sim {

TableCheck check_table(const config::Node& root, bool load_plugins, bool panel) {
  sci::PluginLoader plugins;
  sci::Registry registry;
  sci::register_builtin_modules(registry);
  const sci::Plan plan =
      sci::parse_table(root, registry, plugins, load_plugins ? sci::PluginMode::Load : sci::PluginMode::Inspect);
  const plant::PlantScenario scenario = plant::parse_plant_scenario(root);
  if (const auto pads = root.find("pads")) estimation::parse_pads_config(*pads);
  const RunLimits limits = read_run_limits(root);  // duration_limit and target_tolerance, as run reads them
  sci::check_plan(plan, exec::flight_worlds(root));  // the plan in this room, with these vehicles
  if (!panel) sci::check_ground_script(plan, limits.duration_limit);
  TableCheck c;
  c.plan = sci::describe(plan);
  c.testbed = scenario.testbed.name;
  c.spheres = scenario.spheres.size();
  c.seed = scenario.seed;
  c.duration_limit = limits.duration_limit;
  c.plugins = plan.plugins().size();
  c.unchecked_modules = plan.unchecked_modules();
  return c;
}

}  // namespace spheres::sim
