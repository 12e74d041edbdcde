// libFuzzer target: a maneuver table as YAML text, loaded the way `sphere_sim validate` loads one:
// config::Node::load_string, sci::parse_table against the built-in modules (structure, repeat
// expansion, ${...} expressions, parameters, sequence rules, one instance of every module), then
// sci::describe of the plan. The loader's documented failure is config::ConfigError; anything
// else escaping, a sanitizer report, a crash or a hang is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "spheres/config/yaml_node.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/registry.hpp"

namespace {

spheres::sci::Registry& builtins() {
  static spheres::sci::Registry registry;
  static const bool filled = (spheres::sci::register_builtin_modules(registry), true);
  (void)filled;
  return registry;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const spheres::config::Node root = spheres::config::Node::load_string(text, "fuzz_table.yaml");
    // A `plugins:` list makes the loader dlopen the paths it names, running whatever shared
    // object on this machine the input picks: loading code, not parsing input. Such inputs are
    // skipped; an empty or null list still goes through.
    if (const auto plugins = root.find("plugins"))
      if (!plugins->is_null() && !(plugins->is_sequence() && plugins->size() == 0)) return 0;
    spheres::sci::PluginLoader loader;
    const spheres::sci::Plan plan = spheres::sci::parse_table(root, builtins(), loader);
    (void)spheres::sci::describe(plan);
  } catch (const spheres::config::ConfigError&) {
  }
  return 0;
}
