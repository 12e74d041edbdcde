// sphere_sim validate FILE: load and check a maneuver table without flying it (issue 5 item 6).
// Runs every loader on the same file — the SCI table loader (format, plugins, ground, spheres'
// init/tests and every module and parameter), the plant's scenario reader (testbed, vehicle,
// simulation, true initial states, faults), the PADS configuration reader (`pads:`) and the run's
// limits (simulation.duration_limit, .target_tolerance: every check run applies) — then
// prints the expanded plan. A problem is one
// line "error: file:line:column: key.path: what" and exit code 2 (main.cpp).
#include <memory>
#include <string>

#include <fmt/core.h>

#include "command.hpp"
#include "simulation.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/estimation/pads_config.hpp"
#include "spheres/plant/scenario.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/registry.hpp"

namespace spheres::app {

int validate_table(const std::string& path) {
  const config::Node root = config::Node::load_file(path);
  sci::PluginLoader plugins;
  sci::Registry registry;
  sci::register_builtin_modules(registry);
  const sci::Plan plan = sci::parse_table(root, registry, plugins);
  const plant::PlantScenario scenario = plant::parse_plant_scenario(root);
  if (const auto pads = root.find("pads")) estimation::parse_pads_config(*pads);
  sim::read_run_limits(root);  // simulation.duration_limit and .target_tolerance, as run reads them
  fmt::print("{}", sci::describe(plan));
  fmt::print("plant: testbed '{}', {} sphere(s), seed {}\n", scenario.testbed.name, scenario.spheres.size(),
             scenario.seed);
  fmt::print("ok: {} is valid\n", path);
  return 0;
}

void add_validate_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("validate", "Load and check a maneuver table without flying it; print the expanded plan");
  auto file = std::make_shared<std::string>();
  cmd->add_option("file", *file, "maneuver table (YAML)")->required();
  cmd->callback([&action, file] { action = [file] { return validate_table(*file); }; });
}

}  // namespace spheres::app
