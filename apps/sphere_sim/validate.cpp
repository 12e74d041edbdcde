// sphere_sim validate FILE [--set KEY.PATH=VALUE]... [--load-plugins]: load and check a maneuver table without flying it.
// Runs every loader on the same file — the SCI table loader (format, plugins, ground, spheres'
// init/tests and every module and parameter), the plant's scenario reader (testbed, vehicle,
// simulation, true initial states, faults), the PADS configuration reader (`pads:`) and the run's
// limits (simulation.duration_limit, .target_tolerance), the plan against the room and vehicles
// and the ground script (plan_checks.hpp; --panel skips the script's) — every check run applies —
// then prints the expanded plan. A problem is one
// line "error: file:line:column: key.path: what" and exit code 2 (main.cpp).
//
// Plugins are not loaded by default, since loading runs their code: each is
// checked as a file — allowed directory, permissions, an ELF shared object exporting the entry
// point — and the modules only a plugin could provide are counted as unchecked. --load-plugins
// loads them and checks their modules like built-ins.
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "command.hpp"
#include "set_option.hpp"
#include "spheres/config/overrides.hpp"
#include "spheres/config/yaml_node.hpp"
#include "table_check.hpp"

namespace spheres::app {

int validate_table(const std::string& path, const std::vector<config::Override>& overrides, bool load_plugins,
                   bool panel) {
  const config::Node root = config::Node::load_file(path);
  config::apply_overrides(root, overrides);
  const sim::TableCheck c = sim::check_table(root, load_plugins, panel);
  fmt::print("{}", c.plan);
  fmt::print("plant: testbed '{}', {} sphere(s), seed {}\n", c.testbed, c.spheres, c.seed);
  if (!load_plugins && c.plugins > 0) {
    if (c.unchecked_modules > 0)
      fmt::print("{} module{} from plugins not checked: run with --load-plugins\n", c.unchecked_modules,
                 c.unchecked_modules == 1 ? "" : "s");
    else
      fmt::print("plugins checked as files, not loaded: run with --load-plugins to check their registration\n");
  }
  fmt::print("ok: {} is valid{}\n", path, c.unchecked_modules > 0 ? " (except the unchecked plugin modules)" : "");
  return 0;
}

void add_validate_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("validate", "Load and check a maneuver table without flying it; print the expanded plan");
  auto file = std::make_shared<std::string>();
  auto load_plugins = std::make_shared<bool>(false);
  auto panel = std::make_shared<bool>(false);
  auto overrides = std::make_shared<std::vector<config::Override>>();
  cmd->add_option("file", *file, "maneuver table (YAML)")->required();
  add_set_option(*cmd, overrides);
  cmd->add_flag("--load-plugins", *load_plugins,
                "load the table's plugins (runs their code) and check their modules; by default they are only "
                "checked as files");
  cmd->add_flag("--panel", *panel,
                "the table is flown from sphere_ctl's interactive panel: its ground script may be empty");
  cmd->callback([&action, file, overrides, load_plugins, panel] {
    action = [file, overrides, load_plugins, panel] { return validate_table(*file, *overrides, *load_plugins, *panel); };
  });
}

}  // namespace spheres::app
