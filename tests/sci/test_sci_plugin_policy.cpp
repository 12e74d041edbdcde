// Where a table's plugins may come from (spheres/sci/plugin_policy.hpp): the
// table's directory, the install's (here: the build's) plugin folder, SPHERES_PLUGIN_PATH; never
// a group- or world-writable file or directory. Every case uses private 0700 directories, and a
// copy of a fixture plugin, so that only the directories under test decide.
#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <optional>

#include "../support/private_dir.hpp"
#include "sci_fixtures.hpp"
#include "spheres/sci/plugin_policy.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

/// Sets (or with nullopt unsets) an environment variable for one scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::optional<std::string>& value) : name_(name) {
    if (const char* old = getenv(name)) old_ = old;
    if (value) setenv(name, value->c_str(), 1);
    else unsetenv(name);
  }
  ~ScopedEnv() {
    if (old_) setenv(name_, old_->c_str(), 1);
    else unsetenv(name_);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

std::string table_using(const std::string& plugin) {
  return "format: spheres/1\nname: policy\nplugins: [" + plugin +
         "]\nspheres:\n  - id: 1\n    tests:\n      - test: 1\n        maneuvers:\n"
         "          - name: only\n            sequence:\n              - fixture_marker\n"
         "              - terminate_elapsed: {time: 1.0}\n";
}

/// Loads the table; "" when it loaded (and fixture_marker came from the plugin), else the error,
/// which must sit at the plugins entry.
std::string load(const std::string& table_path) {
  Builtins b;
  sci::PluginLoader loader;
  try {
    sci::load_table(table_path, b.registry, loader);
  } catch (const config::ConfigError& e) {
    INFO(e.what());
    CHECK(e.where().file == table_path);
    CHECK(e.key_path() == "plugins[0]");
    return e.message();
  }
  REQUIRE(b.registry.find("fixture_marker"));
  return "";
}

std::string real(const std::string& p) { return std::filesystem::canonical(p).string(); }

}  // namespace

TEST_CASE("a table cannot load a plugin outside the allowed directories, SPHERES_PLUGIN_PATH adds one",
          "[sci][plugin][policy]") {
  PrivateDir tables, elsewhere;
  const std::string plugin = elsewhere.copy(SPHERES_TEST_PLUGIN_CONSTRUCTOR, "libelsewhere.so");
  const std::string table = tables.write("table.yaml", table_using(plugin));
  {
    ScopedEnv env("SPHERES_PLUGIN_PATH", std::nullopt);
    const std::string e = load(table);
    INFO(e);
    REQUIRE_THAT(e, Catch::StartsWith("plugin '" + real(plugin) + "': refused: not in an allowed plugin directory"));
    const std::string listed = e.substr(e.find("allowed plugin directories: "));
    REQUIRE_THAT(listed, Catch::Contains(real(tables.path())));      // the allowed ones are listed,
    REQUIRE_THAT(listed, !Catch::Contains(real(elsewhere.path())));  // the plugin's is not one
  }
  {
    // Empty and missing entries are skipped.
    ScopedEnv env("SPHERES_PLUGIN_PATH", "::/no/such/dir:" + elsewhere.path());
    REQUIRE(load(table) == "");
  }
  {
    // A relative path may not climb out of the table's directory either.
    ScopedEnv env("SPHERES_PLUGIN_PATH", std::nullopt);
    const std::string climbing = "../" + std::filesystem::path(elsewhere.path()).filename().string() + "/libelsewhere.so";
    const std::string t2 = tables.write("climb.yaml", table_using(climbing));
    REQUIRE_THAT(load(t2), Catch::Contains("refused: not in an allowed plugin directory"));
  }
}

TEST_CASE("a plugin next to its table loads, a symbolic link to one elsewhere does not", "[sci][plugin][policy]") {
  ScopedEnv env("SPHERES_PLUGIN_PATH", std::nullopt);
  PrivateDir tables, elsewhere;
  tables.copy(SPHERES_TEST_PLUGIN_CONSTRUCTOR, "plugins/libnext.so");
  REQUIRE(load(tables.write("next.yaml", table_using("plugins/libnext.so"))) == "");

  const std::string target = elsewhere.copy(SPHERES_TEST_PLUGIN_CONSTRUCTOR, "libtarget.so");
  std::filesystem::create_symlink(target, tables / "liblink.so");
  const std::string e = load(tables.write("link.yaml", table_using("liblink.so")));
  INFO(e);
  // Judged by where the link leads, which the message shows.
  REQUIRE_THAT(e, Catch::Contains("(" + real(target) + "): refused: not in an allowed plugin directory"));
}

TEST_CASE("a group- or world-writable plugin file or directory is refused, sticky ones like /tmp too",
          "[sci][plugin][policy]") {
  PrivateDir tables, trusted;
  ScopedEnv env("SPHERES_PLUGIN_PATH", trusted.path());
  const std::string sub = trusted / "sub";
  const std::string plugin = trusted.copy(SPHERES_TEST_PLUGIN_CONSTRUCTOR, "sub/libtrusted.so");
  const std::string table = tables.write("table.yaml", table_using(plugin));
  REQUIRE(load(table) == "");

  struct Case {
    std::string path;
    mode_t mode;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {plugin, 0775, "file " + real(plugin) + " is group-writable (mode 0775)"},
      {plugin, 0757, "file " + real(plugin) + " is world-writable (mode 0757)"},
      {sub, 0770, "directory " + real(sub) + " is group-writable (mode 0770)"},
      // The allowed directory itself counts; a sticky world-writable one (as /tmp) is refused.
      {trusted.path(), 01777, "directory " + real(trusted.path()) + " is world-writable (mode 1777)"},
  };
  for (const Case& c : cases) {
    INFO(c.expected);
    struct stat before {};
    REQUIRE(::stat(c.path.c_str(), &before) == 0);
    set_mode(c.path, c.mode);
    const std::string e = load(table);
    set_mode(c.path, before.st_mode & 07777);
    INFO(e);
    REQUIRE_THAT(e, Catch::Contains("refused: " + c.expected));
    REQUIRE_THAT(e, Catch::Contains("allowed plugin directories: "));
  }
  REQUIRE(load(table) == "");  // modes restored: accepted again
}

TEST_CASE("the plugin policy lists the table's directory, the build's plugin folder and SPHERES_PLUGIN_PATH",
          "[sci][plugin][policy]") {
  PrivateDir tables, extra;
  ScopedEnv env("SPHERES_PLUGIN_PATH", extra.path() + ":" + extra.path());  // listed once
  const sci::PluginPolicy p = sci::PluginPolicy::for_table(tables / "t.yaml");
  // These tests run from the build tree, where the project's plugins are built.
  const std::string build_plugins = real(std::filesystem::path(SPHERES_TEST_PLUGIN_CONSTRUCTOR).parent_path().string());
  REQUIRE(p.roots == std::vector<std::string>{real(tables.path()), build_plugins, real(extra.path())});
}
