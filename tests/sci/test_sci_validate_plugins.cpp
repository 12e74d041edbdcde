// `sphere_sim validate` checks a table's plugins without running their code unless asked to:
// the files are read as ELF images (sci::inspect_plugin_file), and modules only
// a plugin could provide are reported as unchecked. `--load-plugins` loads and checks them.
#include <elf.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "../support/private_dir.hpp"
#include "../support/run_command.hpp"
#include "sci_fixtures.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/plugin_policy.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

std::vector<char> bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string write_bytes(const PrivateDir& dir, const std::string& name, const std::vector<char>& b) {
  const std::string p = dir / name;
  std::ofstream(p, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
  return p;
}

/// The PluginError inspect_plugin_file throws for `path` (fails the test when there is none).
sci::PluginError inspect_error(const std::string& path) {
  try {
    sci::inspect_plugin_file(path);
  } catch (const sci::PluginError& e) {
    return e;
  }
  FAIL("expected a PluginError for " << path);
  throw std::logic_error("unreachable");
}

}  // namespace

TEST_CASE("validate does not run a plugin's code unless given --load-plugins", "[sci][validate][plugin][app]") {
  PrivateDir dir;
  const std::string marker = dir / "constructor-ran";
  const std::string text = std::string("format: spheres/1\nname: marker\ntestbed: iss\nvehicle: flight\nplugins: [") +
                           SPHERES_TEST_PLUGIN_CONSTRUCTOR +
                           "]\nground:\n  - {at: 0.0, cmd: power_on}\n  - {at: 1.0, cmd: begin_test, test: 1}\n"
                           "spheres:\n  - id: 1\n    true_initial_state: {position: [1.0, 1.0, 1.0]}\n"
                           "    tests:\n      - test: 1\n        maneuvers:\n"
                           "          - name: only\n            sequence:\n"
                           "              - fixture_marker\n"
                           "              - fixture_marker\n"
                           "              - terminate_elapsed: {time: 1.0}\n";
  const std::string table = dir.write("table.yaml", text);
  const std::string env = "SPHERES_TEST_CONSTRUCTOR_MARKER=" + marker + " ";

  const CommandResult plain = run_command(env + SPHERE_SIM_EXE + " validate " + table);
  INFO(plain.out);
  REQUIRE(plain.exit_code == 0);
  REQUIRE_FALSE(std::filesystem::exists(marker));  // the library's constructor did not run
  REQUIRE_THAT(plain.out, Catch::Contains("2 modules from plugins not checked: run with --load-plugins"));
  REQUIRE_THAT(plain.out, Catch::Contains("fixture_marker (from a plugin, not loaded: not checked)"));
  REQUIRE_THAT(plain.out, Catch::Contains("ok: " + table + " is valid"));

  const CommandResult loaded = run_command(env + SPHERE_SIM_EXE + " validate --load-plugins " + table);
  INFO(loaded.out);
  REQUIRE(loaded.exit_code == 0);
  REQUIRE(std::filesystem::exists(marker));  // the fixture itself works: loading runs it
  REQUIRE_THAT(loaded.out, Catch::Contains("fixture_marker (terminator)"));
  REQUIRE_THAT(loaded.out, !Catch::Contains("not checked"));
}

TEST_CASE("validate without loading still refuses a file that is no plugin, at its plugins entry",
          "[sci][validate][plugin][app]") {
  PrivateDir dir;
  dir.write("text.so", "this is text, not an ELF file\n");
  struct Case {
    std::string plugin;
    std::string message;
  };
  for (const Case& c : {Case{"text.so", "not an ELF shared object"},
                        Case{SPHERES_TEST_PLUGIN_NO_ENTRY, "does not export spheres_register_modules"}}) {
    INFO(c.plugin);
    const std::string text = "format: spheres/1\nname: bad\ntestbed: iss\nvehicle: flight\nplugins: [" + c.plugin +
                             "]\nground:\n  - {at: 0.0, cmd: power_on}\n  - {at: 1.0, cmd: begin_test, test: 1}\n"
                           "spheres:\n  - id: 1\n    true_initial_state: {position: [1.0, 1.0, 1.0]}\n"
                             "    tests:\n      - test: 1\n        maneuvers:\n"
                             "          - name: only\n            sequence:\n"
                             "              - terminate_elapsed: {time: 1.0}\n";
    const std::string table = dir.write("bad.yaml", text);
    const CommandResult r = run_command(std::string(SPHERE_SIM_EXE) + " validate " + table);
    INFO(r.out);
    REQUIRE(r.exit_code == 2);
    const std::string at = table + ":" + std::to_string(line_of(text, c.plugin)) + ":" +
                           std::to_string(column_of(text, c.plugin)) + ": plugins[0]: plugin '";
    REQUIRE_THAT(r.out, Catch::StartsWith("error: " + at));
    REQUIRE_THAT(r.out, Catch::Contains(c.message));
  }
}

TEST_CASE("the ELF check accepts plugins and rejects truncated and corrupted files without reading out of bounds",
          "[sci][plugin][elf]") {
  // Real plugins pass; one without the entry symbol, and a program, do not.
  sci::inspect_plugin_file(SPHERES_EXAMPLE_PLUGIN);
  sci::inspect_plugin_file(SPHERES_TEST_PLUGIN_MISBEHAVING);
  REQUIRE(inspect_error(SPHERES_TEST_PLUGIN_NO_ENTRY).code() == sci::PluginError::Code::MissingEntry);
  inspect_error(SPHERE_SIM_EXE);  // a program: not a shared object, or (a PIE) without the entry point

  PrivateDir dir;
  const std::vector<char> good = bytes_of(SPHERES_EXAMPLE_PLUGIN);
  REQUIRE(good.size() > 4096);
  std::vector<std::pair<std::string, std::vector<char>>> bad;
  bad.emplace_back("empty.so", std::vector<char>{});
  bad.emplace_back("header-only.so", std::vector<char>(good.begin(), good.begin() + 40));  // shorter than Elf64_Ehdr
  bad.emplace_back("truncated.so", std::vector<char>(good.begin(), good.begin() + 4096));  // section headers cut off
  auto patched = [&](std::size_t offset, std::uint64_t value) {
    std::vector<char> b = good;
    std::memcpy(b.data() + offset, &value, sizeof value);
    return b;
  };
  // Section headers at an offset that overflows when their size is added.
  bad.emplace_back("shoff.so", patched(offsetof(Elf64_Ehdr, e_shoff), ~std::uint64_t{0} - 8));
  // Every section header's offset and size made huge: the dynamic symbol table points outside.
  {
    std::vector<char> b = good;
    Elf64_Ehdr eh;
    std::memcpy(&eh, b.data(), sizeof eh);
    for (std::uint64_t i = 0; i < eh.e_shnum; ++i) {
      const std::size_t at = static_cast<std::size_t>(eh.e_shoff + i * sizeof(Elf64_Shdr));
      const std::uint64_t huge = ~std::uint64_t{0} / 2;
      std::memcpy(b.data() + at + offsetof(Elf64_Shdr, sh_offset), &huge, sizeof huge);
      std::memcpy(b.data() + at + offsetof(Elf64_Shdr, sh_size), &huge, sizeof huge);
    }
    bad.emplace_back("sections.so", b);
  }
  // A 32-bit class byte.
  {
    std::vector<char> b = good;
    b[EI_CLASS] = ELFCLASS32;
    bad.emplace_back("class.so", b);
  }
  for (const auto& [name, b] : bad) {
    INFO(name);
    const sci::PluginError e = inspect_error(write_bytes(dir, name, b));
    INFO(e.what());
    REQUIRE(e.code() == sci::PluginError::Code::NotLoadable);
    REQUIRE_THAT(std::string(e.what()), Catch::Contains("not an ELF shared object"));
  }
}
