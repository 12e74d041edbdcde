// sphere_sim validate FILE [--load-plugins]: load and check a maneuver table without flying it
// (issue 5 item 6).
// Runs every loader on the same file — the SCI table loader (format, plugins, ground, spheres'
// init/tests and every module and parameter), the plant's scenario reader (testbed, vehicle,
// simulation, true initial states, faults), the PADS configuration reader (`pads:`) and the run's
// limits (simulation.duration_limit, .target_tolerance), the plan against the room and vehicles
// and the ground script (plan_checks.hpp; --panel skips the script's) — every check run applies —
// then prints the expanded plan. A problem is one
// line "error: file:line:column: key.path: what" and exit code 2 (main.cpp).
//
// Plugins are not loaded by default, since loading runs their code (issue 13 item 5): each is
// checked as a file — allowed directory, permissions, an ELF shared object exporting the entry
// point — and the modules only a plugin could provide are counted as unchecked. --load-plugins
// loads them and checks their modules like built-ins.
#include <memory>
#include <string>

#include <fmt/core.h>

#include "command.hpp"
#include "simulation.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/estimation/pads_config.hpp"
#include "spheres/executive/flight_software.hpp"
#include "spheres/plant/scenario.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plan_checks.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/registry.hpp"

namespace spheres::app {

int validate_table(const std::string& path, bool load_plugins, bool panel) {
  const config::Node root = config::Node::load_file(path);
  sci::PluginLoader plugins;
  sci::Registry registry;
  sci::register_builtin_modules(registry);
  const sci::Plan plan =
      sci::parse_table(root, registry, plugins, load_plugins ? sci::PluginMode::Load : sci::PluginMode::Inspect);
  const plant::PlantScenario scenario = plant::parse_plant_scenario(root);
  if (const auto pads = root.find("pads")) estimation::parse_pads_config(*pads);
  const sim::RunLimits limits = sim::read_run_limits(root);  // duration_limit and target_tolerance, as run reads them
  sci::check_plan(plan, exec::flight_worlds(root));  // the plan in this room, with these vehicles
  if (!panel) sci::check_ground_script(plan, limits.duration_limit);
  fmt::print("{}", sci::describe(plan));
  fmt::print("plant: testbed '{}', {} sphere(s), seed {}\n", scenario.testbed.name, scenario.spheres.size(),
             scenario.seed);
  const int unchecked = plan.unchecked_modules();
  if (!load_plugins && !plan.plugins().empty()) {
    if (unchecked > 0)
      fmt::print("{} module{} from plugins not checked: run with --load-plugins\n", unchecked, unchecked == 1 ? "" : "s");
    else
      fmt::print("plugins checked as files, not loaded: run with --load-plugins to check their registration\n");
  }
  fmt::print("ok: {} is valid{}\n", path, unchecked > 0 ? " (except the unchecked plugin modules)" : "");
  return 0;
}

void add_validate_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("validate", "Load and check a maneuver table without flying it; print the expanded plan");
  auto file = std::make_shared<std::string>();
  auto load_plugins = std::make_shared<bool>(false);
  auto panel = std::make_shared<bool>(false);
  cmd->add_option("file", *file, "maneuver table (YAML)")->required();
  cmd->add_flag("--load-plugins", *load_plugins,
                "load the table's plugins (runs their code) and check their modules; by default they are only "
                "checked as files");
  cmd->add_flag("--panel", *panel,
                "the table is flown from sphere_ctl's interactive panel: its ground script may be empty");
  cmd->callback([&action, file, load_plugins, panel] {
    action = [file, load_plugins, panel] { return validate_table(*file, *load_plugins, *panel); };
  });
}

}  // namespace spheres::app
