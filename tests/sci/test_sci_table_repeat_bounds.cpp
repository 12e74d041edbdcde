// Repeat expansion stays bounded: a repeat block with an empty maneuver list is an error, so that
// nested repeats cannot multiply into work that adds no maneuver (and so never reaches the
// 200-maneuver limit). Regression for a hang of the table loader (tests/fuzz/fuzz_table times out
// on the nested table below without the check).
#include <chrono>
#include <string>

#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

// One sphere, one test: a plain maneuver, then `repeats` (YAML lines at 10 spaces' indent).
std::string table(const std::string& repeats) {
  return "format: spheres/1\n"
         "name: repeat-bounds\n"
         "spheres:\n"
         "  - id: 1\n"
         "    tests:\n"
         "      - test: 1\n"
         "        maneuvers:\n"
         "          - name: first\n"
         "            sequence: [terminate_elapsed: {time: 1}]\n" +
         repeats;
}

config::ConfigError load_error(const std::string& text) {
  Builtins b;
  sci::PluginLoader loader;
  try {
    sci::parse_table(config::Node::load_string(text, "repeat_bounds.yaml"), b.registry, loader);
  } catch (const config::ConfigError& e) {
    return e;
  }
  FAIL("the table loaded");
  return config::ConfigError({}, "", "");
}

}  // namespace

TEST_CASE("a repeat block with a non-empty list still loads", "[sci][table][repeat]") {
  // Control for the cases below: the same shape with one maneuver in the body is valid.
  Builtins b;
  sci::PluginLoader loader;
  const std::string text = table(
      "          - repeat: {for: k, count: 3}\n"
      "            maneuvers:\n"
      "              - {name: \"r${k}\", sequence: [terminate_elapsed: {time: 1}]}\n");
  const sci::Plan plan = sci::parse_table(config::Node::load_string(text, "ok.yaml"), b.registry, loader);
  CHECK(plan.sphere(1)->test(1)->maneuvers.size() == 4);
}

TEST_CASE("a repeat block with an empty maneuver list is an error at that list", "[sci][table][repeat]") {
  const std::string text = table(
      "          - repeat: {for: k, count: 2}\n"
      "            maneuvers: []\n");
  const config::ConfigError e = load_error(text);
  CHECK(e.key_path() == "spheres[0].tests[0].maneuvers[1].maneuvers");
  CHECK(e.message().find("expected a non-empty list of maneuvers to repeat") != std::string::npos);
  CHECK(e.where().line == 11);  // the `maneuvers: []` line
}

TEST_CASE("nested repeats around an empty list are refused at once, not expanded", "[sci][table][repeat]") {
  // 200^4 expansions of nothing: before the fix this ran far past any test timeout.
  const std::string text = table(
      "          - repeat: {for: a, count: 200}\n"
      "            maneuvers:\n"
      "              - repeat: {for: b, count: 200}\n"
      "                maneuvers:\n"
      "                  - repeat: {for: c, count: 200}\n"
      "                    maneuvers:\n"
      "                      - repeat: {for: d, count: 200}\n"
      "                        maneuvers: []\n");
  const auto start = std::chrono::steady_clock::now();
  const config::ConfigError e = load_error(text);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  CHECK(e.message().find("expected a non-empty list of maneuvers to repeat") != std::string::npos);
  CHECK(e.key_path() == "spheres[0].tests[0].maneuvers[1].maneuvers[0].maneuvers[0].maneuvers[0].maneuvers");
  CHECK(seconds < 5.0);  // generous for ASan on a loaded machine; the check itself is immediate
}
