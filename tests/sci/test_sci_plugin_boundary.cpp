// The plugin boundary: whatever a plugin's entry point, a module factory or a
// module's step throws — a std::exception or anything else — becomes one located error naming the
// table entry, the plugin and what went wrong. (Crashes are tested in a child process:
// tests/apps/test_sphere_sim_plugin_failures.cpp.)
#include <filesystem>

#include "../support/private_dir.hpp"
#include "sci_fixtures.hpp"
#include "spheres/sci/plugin_boundary.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

std::string resolved(const char* path) { return std::filesystem::canonical(path).string(); }

/// A one-sphere table with `plugins: [plugin]` and one maneuver whose sequence is `module`.
std::string table(const std::string& plugin, const std::string& module) {
  return "format: spheres/1\nname: boundary\nplugins: [" + plugin +
         "]\nspheres:\n  - id: 1\n    tests:\n      - test: 1\n        maneuvers:\n"
         "          - name: only\n            sequence:\n              - " +
         module + "\n";
}

config::ConfigError load_error(const std::string& path) {
  Builtins b;
  sci::PluginLoader loader;
  try {
    sci::load_table(path, b.registry, loader);
  } catch (const config::ConfigError& e) {
    return e;
  }
  FAIL("expected a ConfigError from " << path);
  throw std::logic_error("unreachable");
}

}  // namespace

TEST_CASE("a plugin entry point that throws an int or a std exception is an error at its plugins entry",
          "[sci][plugin][boundary]") {
  PrivateDir dir;
  struct Case {
    const char* plugin;
    const char* what;
  };
  for (const Case& c : {Case{SPHERES_TEST_PLUGIN_THROW_INT, "an exception that is not a std::exception"},
                        Case{SPHERES_TEST_PLUGIN_THROW_STD, "the fixture's entry point gave up"}}) {
    INFO(c.plugin);
    const std::string text = table(c.plugin, "terminate_elapsed: {time: 1.0}");
    const std::string path = dir.write("entry.yaml", text);
    const config::ConfigError e = load_error(path);
    INFO(e.what());
    REQUIRE(e.where().file == path);
    REQUIRE(e.where().line == line_of(text, c.plugin));
    REQUIRE(e.where().column == column_of(text, c.plugin));
    REQUIRE(e.key_path() == "plugins[0]");
    REQUIRE(e.message() == "plugin '" + resolved(c.plugin) + "': its entry point threw: " + c.what);
  }
}

TEST_CASE("a plugin module factory that throws a non-std exception is an error at the module's table entry",
          "[sci][plugin][boundary]") {
  PrivateDir dir;
  const std::string text = table(SPHERES_TEST_PLUGIN_MISBEHAVING, "fixture_throw_factory");
  const std::string path = dir.write("factory.yaml", text);
  const config::ConfigError e = load_error(path);
  INFO(e.what());
  REQUIRE(e.where().file == path);
  REQUIRE(e.where().line == line_of(text, "fixture_throw_factory"));
  REQUIRE(e.where().column == column_of(text, "fixture_throw_factory"));
  REQUIRE(e.message() == "module 'fixture_throw_factory' of plugin '" + resolved(SPHERES_TEST_PLUGIN_MISBEHAVING) +
                             "': an exception that is not a std::exception");
}

TEST_CASE("a plugin module that throws in step ends the maneuver with a ModuleError naming plugin, module and place",
          "[sci][plugin][boundary]") {
  PrivateDir dir;
  struct Case {
    const char* what;
    const char* message;
  };
  for (const Case& c : {Case{"std", "fixture step failed"}, Case{"other", "an exception that is not a std::exception"}}) {
    INFO(c.what);
    const std::string module = std::string("fixture_throw_step: {what: ") + c.what + "}";
    const std::string text = table(SPHERES_TEST_PLUGIN_MISBEHAVING, module);
    const std::string path = dir.write("step.yaml", text);
    Builtins b;
    sci::PluginLoader loader;
    const sci::Plan plan = sci::load_table(path, b.registry, loader);
    sci::Maneuver m(1, plan.sphere(1)->test(1)->maneuvers[0]);
    m.reset();
    FakeSphere s;
    const std::string expected = path + ":" + std::to_string(line_of(text, module)) + ":" +
                                 std::to_string(column_of(text, module)) + ": module 'fixture_throw_step' of plugin '" +
                                 resolved(SPHERES_TEST_PLUGIN_MISBEHAVING) + "' threw in step: " + c.message;
    bool threw = false;
    try {
      s.run(m);
    } catch (const sci::ModuleError& e) {
      threw = true;
      REQUIRE(std::string(e.what()) == expected);
    }
    REQUIRE(threw);
    // The crash handler's mark was taken down while the exception left the module.
    REQUIRE(sci::running_plugin_site() == nullptr);
  }
}

TEST_CASE("a built-in module's step runs without the plugin mark, and a plan read without plugins cannot fly",
          "[sci][plugin][boundary]") {
  Builtins b;
  sci::Maneuver m = b.maneuver({{"terminate_elapsed", {{"time", {1.0}}}}});
  FakeSphere s;
  s.run(m);
  REQUIRE(sci::running_plugin_site() == nullptr);

  PrivateDir dir;
  const std::string path = dir.write("inspect.yaml", table(SPHERES_TEST_PLUGIN_MISBEHAVING, "fixture_throw_factory"));
  sci::PluginLoader loader;
  const sci::Plan plan = sci::load_table(path, b.registry, loader, sci::PluginMode::Inspect);
  REQUIRE(plan.unchecked_modules() == 1);
  REQUIRE(loader.loaded().empty());
  REQUIRE_THROWS_AS(sci::ManeuverRunner(plan, 1), std::invalid_argument);
}
