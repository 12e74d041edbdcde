// Every problem in a maneuver table is a ConfigError naming file, line, column and key path, and
// nothing flies. One valid base table; each case breaks it in one way.
#include <string>
#include <vector>

#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

const std::string kBase = R"(format: spheres/1
name: errors
testbed: iss
vehicle: flight
plugins: []
simulation: {seed: 1}
ground:
  - {at: 0.0, cmd: power_on}
  - {at: 5.0, cmd: begin_test, test: 1}
spheres:
  - id: 1
    pads_master: true
    init: {position: [1.0, 1.0, 1.0], control_frequency: 10}
    tests:
      - test: 1
        maneuvers:
          - name: hold
            sequence:
              - regulate_specified: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
              - control_attitude_nlpd: {gain_angle: 0.03, gain_rate: 0.06}
              - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
              - mix_simple: {min_pulse_ms: 15}
              - terminate_hold_pos: {threshold: 0.02, hold_time: 3.0}
              - goto_maneuver: {maneuver: next}
          - repeat: {for: k, values: [0.1, 0.2]}
            maneuvers:
              - name: "step ${k}"
                sequence:
                  - regulate_polar: {radius: "${k}", angle: 0.0, center: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}
                  - control_position_pd: {gain_pos: 2.0, gain_vel: 4.0}
                  - terminate_elapsed: {time: 5.0}
                  - send_terminate: {sphere: 2, maneuver: last, delay: 0.5, when: terminate}
          - name: last
            sequence:
              - telemetry: {to: [2]}
              - terminate_commanded
  - id: 2
    tests:
      - test: 1
        maneuvers:
          - name: last
            sequence:
              - circle_z_lag: {radius: 0.5, center: [1.0, 1.0, 1.0], lag_angle: 3.14, leader: 1}
              - thrusters_timed: {thrusters: [1, 4, 12], on_time: 0.05}
              - terminate_commanded
)";

struct Edit {
  std::string from, to;
};
struct Case {
  const char* what;
  std::vector<Edit> edits;
  std::string key;      // expected key path
  std::string message;  // expected part of the message
  std::string at;       // text whose first character is the reported position
  int occurrence = 0;   // which occurrence of `at` in the edited table (0 = first)
};

std::string apply(std::string text, const std::vector<Edit>& edits) {
  for (const Edit& e : edits) {
    const auto p = text.find(e.from);
    REQUIRE(p != std::string::npos);
    text.replace(p, e.from.size(), e.to);
  }
  return text;
}

std::size_t find_nth(const std::string& text, const std::string& needle, int n) {
  std::size_t p = text.find(needle);
  while (p != std::string::npos && n-- > 0) p = text.find(needle, p + 1);
  return p;
}

int line_at(const std::string& text, std::size_t pos) {
  int line = 1;
  for (std::size_t i = 0; i < pos; ++i) line += text[i] == '\n';
  return line;
}
int column_at(const std::string& text, std::size_t pos) {
  const auto start = text.rfind('\n', pos == 0 ? 0 : pos - 1);
  return static_cast<int>(pos - (start == std::string::npos ? 0 : start + 1)) + 1;
}

const std::string kMaster2 = "  - id: 2\n    pads_master: true\n";

}  // namespace

TEST_CASE("the base table of the error cases is valid", "[sci][table][errors]") {
  Builtins b;
  sci::PluginLoader loader;
  test::TempFile f("base.yaml", kBase);
  const sci::Plan plan = sci::load_table(f.path(), b.registry, loader);
  REQUIRE(plan.sphere(1)->test(1)->maneuvers.size() == 4);
  REQUIRE(plan.sphere(2)->test(1)->maneuvers.size() == 1);
}

TEST_CASE("malformed tables: each problem names file, line, column and key path", "[sci][table][errors]") {
  const std::string seq0 = "spheres[0].tests[0].maneuvers[0].sequence";
  const std::string rep = "spheres[0].tests[0].maneuvers[1].maneuvers[0].sequence";
  const std::vector<Case> cases = {
      {"YAML syntax", {{"name: errors", "name: [errors"}}, "", "YAML syntax error", "", 0},
      {"unsupported format", {{"format: spheres/1", "format: spheres/2"}}, "format",
       "unsupported format 'spheres/2' (expected spheres/1)", "spheres/2"},
      {"unknown top-level key", {{"plugins: []", "plugin: []"}}, "plugin", "unknown key 'plugin' (did you mean plugins?)",
       "plugin:"},
      {"unknown key in a sphere", {{"    pads_master: true", "    pads_mastr: true"}}, "spheres[0].pads_mastr",
       "unknown key 'pads_mastr' (did you mean pads_master?)", "pads_mastr"},
      {"unknown key in init", {{"control_frequency: 10", "control_freq: 10"}}, "spheres[0].init.control_freq",
       "unknown key 'control_freq'", "control_freq"},
      {"unknown key in a maneuver", {{"          - name: hold", "          - nmae: hold"}},
       "spheres[0].tests[0].maneuvers[0].nmae", "unknown key 'nmae' (did you mean name?)", "nmae"},
      {"unknown module", {{"mix_simple: {", "mix_simpel: {"}}, seq0 + "[3].mix_simpel",
       "unknown module 'mix_simpel' (did you mean mix_simple?)", "mix_simpel"},
      {"unknown parameter", {{"gain_rate: 0.06}", "gain_rat: 0.06}"}}, seq0 + "[1].control_attitude_nlpd.gain_rat",
       "unknown parameter 'gain_rat' of control_attitude_nlpd (did you mean gain_rate or max_rate?)", "gain_rat"},
      {"missing parameter", {{"{threshold: 0.02, hold_time: 3.0}", "{threshold: 0.02}"}}, seq0 + "[4].terminate_hold_pos",
       "missing parameter 'hold_time' of terminate_hold_pos", "{threshold: 0.02}"},
      {"wrong type", {{"min_pulse_ms: 15", "min_pulse_ms: fifteen"}}, seq0 + "[3].mix_simple.min_pulse_ms",
       "expected a number, got 'fifteen'", "fifteen"},
      {"not an integer", {{"min_pulse_ms: 15", "min_pulse_ms: 15.5"}}, seq0 + "[3].mix_simple.min_pulse_ms",
       "expected an integer, got 15.5", "15.5"},
      {"out of range", {{"hold_time: 3.0", "hold_time: -3.0"}}, seq0 + "[4].terminate_hold_pos.hold_time",
       "value -3 is out of range [0, 86400]", "-3.0"},
      {"vector of wrong length", {{"[1.0, 1.0, 1.0], quaternion", "[1.0, 1.0], quaternion"}},
       seq0 + "[0].regulate_specified.position", "expected a list of 3 numbers, got 2", "[1.0, 1.0], quaternion"},
      {"non-unit quaternion", {{"quaternion: [0, 0, 0, 1]}", "quaternion: [0, 0, 0.5, 1]}"}},
       seq0 + "[0].regulate_specified.quaternion", "quaternion must have unit length (|q| = 1.118033989)", "[0, 0, 0.5, 1]"},
      {"bad expression", {{"radius: \"${k}\"", "radius: \"${k +* 2}\""}}, rep + "[0].regulate_polar.radius",
       "bad expression '${k +* 2}': ", "\"${k +* 2}\""},
      {"unknown name in an expression", {{"radius: \"${k}\"", "radius: \"${kk}\""}}, rep + "[0].regulate_polar.radius",
       "bad expression '${kk}'", "\"${kk}\""},
      {"expression out of range", {{"radius: \"${k}\"", "radius: \"${k - 1}\""}}, rep + "[0].regulate_polar.radius",
       "value -0.9 of '${k - 1}' is out of range [0, 10] (with k = 0.1)", "\"${k - 1}\""},
      // muparser reads "1,5" as two results and returns the last: a gain of 5 would fly.
      {"comma in an expression", {{"gain_pos: 2.0", "gain_pos: \"${1,5}\""}}, seq0 + "[2].control_position_pd.gain_pos",
       "bad expression '${1,5}': gives 2 values separated by commas", "\"${1,5}\""},
      {"a quoted number", {{"gain_pos: 2.0", "gain_pos: \"2.0\""}}, seq0 + "[2].control_position_pd.gain_pos",
       "expected a number, got the string '2.0' (write it without quotes)", "\"2.0\""},
      {"a quoted integer", {{"min_pulse_ms: 15", "min_pulse_ms: '15'"}}, seq0 + "[3].mix_simple.min_pulse_ms",
       "got the string '15'", "'15'"},
      {"a denormal number", {{"hold_time: 3.0", "hold_time: 1e-310"}}, seq0 + "[4].terminate_hold_pos.hold_time",
       "expected a number, got the denormal '1e-310'", "1e-310"},
      {"bad repeat variable", {{"for: k", "for: 2k"}}, "spheres[0].tests[0].maneuvers[1].repeat.for",
       "'2k' is not a variable name", "2k"},
      {"test number out of range", {{"      - test: 1\n        maneuvers:\n          - name: hold", "      - test: 201\n        maneuvers:\n          - name: hold"}},
       "spheres[0].tests[0].test", "value 201 is out of range [1, 200]", "201"},
      {"test defined twice",
       {{"  - id: 2\n", "      - test: 1\n        maneuvers: [{name: x, sequence: [terminate_nreps: {count: 1}]}]\n  - id: 2\n"}},
       "spheres[0].tests[1].test", "test 1 is defined twice for sphere 1", "1\n        maneuvers: [{name: x"},
      {"more than 200 maneuvers after expansion", {{"values: [0.1, 0.2]", "count: 200"}, {"radius: \"${k}\"", "radius: \"${k + 1}\""}},
       "spheres[0].tests[0].maneuvers", "more than 200 maneuvers in this test after repeat expansion", "- name: hold"},
      {"repeat with an empty body",
       {{"values: [0.1, 0.2]}\n            maneuvers:\n",
         "values: [0.1, 0.2]}\n            maneuvers: []\n          - repeat: {for: j, count: 1}\n            maneuvers:\n"}},
       "spheres[0].tests[0].maneuvers[1].maneuvers", "expected a non-empty list of maneuvers to repeat", "[]", 1},
      {"goto a maneuver that does not exist", {{"goto_maneuver: {maneuver: next}", "goto_maneuver: {maneuver: 9}"}},
       seq0 + "[5].goto_maneuver.maneuver", "maneuver 9 does not exist: test 1 of sphere 1 has 4 maneuvers", "9}"},
      {"goto an unknown name", {{"goto_maneuver: {maneuver: next}", "goto_maneuver: {maneuver: hodl}"}},
       seq0 + "[5].goto_maneuver.maneuver", "no maneuver named 'hodl' in test 1 of sphere 1 (did you mean hold?)", "hodl"},
      {"ambiguous maneuver name", {{"name: \"step ${k}\"", "name: step"}, {"{maneuver: next}", "{maneuver: step}"}},
       seq0 + "[5].goto_maneuver.maneuver", "maneuver name 'step' is ambiguous in test 1 of sphere 1: maneuvers 2, 3 have it",
       "step}"},
      {"sphere referenced but absent", {{"sphere: 2, maneuver: last", "sphere: 3, maneuver: last"}},
       rep + "[3].send_terminate.sphere", "sphere 3 is not in this table (spheres: 1, 2)", "3, maneuver: last"},
      {"leader absent", {{"leader: 1}", "leader: 3}"}}, "spheres[1].tests[0].maneuvers[0].sequence[0].circle_z_lag.leader",
       "sphere 3 is not in this table", "3}"},
      {"telemetry to itself", {{"to: [2]", "to: [1]"}}, "spheres[0].tests[0].maneuvers[2].sequence[0].telemetry.to[0]",
       "sphere 1 is this sphere; name another one", "1]}\n              - terminate_commanded"},
      {"thruster 13", {{"[1, 4, 12]", "[1, 4, 13]"}},
       "spheres[1].tests[0].maneuvers[0].sequence[1].thrusters_timed.thrusters[2]", "value 13 is out of range [1, 12]", "13]"},
      {"thruster listed twice", {{"[1, 4, 12]", "[1, 4, 4]"}},
       "spheres[1].tests[0].maneuvers[0].sequence[1].thrusters_timed.thrusters[2]", "4 is listed twice", "4]"},
      {"bad choice", {{"when: terminate", "when: finish"}}, rep + "[3].send_terminate.when",
       "'finish' is not one of: start, terminate", "finish"},
      {"two modules in one entry", {{"              - mix_simple: {min_pulse_ms: 15}\n", "              - mix_simple: {min_pulse_ms: 15}\n                terminate_nreps: {count: 1}\n"}},
       seq0 + "[3]", "each sequence entry names one module, found 2 keys (mix_simple, terminate_nreps)", "mix_simple"},
      {"goto before any terminator",
       {{"              - terminate_hold_pos: {threshold: 0.02, hold_time: 3.0}\n              - goto_maneuver: {maneuver: next}",
         "              - goto_maneuver: {maneuver: next}\n              - terminate_hold_pos: {threshold: 0.02, hold_time: 3.0}"}},
       seq0 + "[4].goto_maneuver", "goto_maneuver must come after a terminator in the sequence (4.3.6)", "goto_maneuver"},
      {"maneuver without a terminator", {{"              - telemetry: {to: [2]}\n              - terminate_commanded", "              - telemetry: {to: [2]}"}},
       "spheres[0].tests[0].maneuvers[2].sequence", "maneuver 4 ('last') has no terminator and would never end", "- telemetry"},
      {"controller without a command", {{"              - regulate_specified: {position: [1.0, 1.0, 1.0], quaternion: [0, 0, 0, 1]}\n", ""}},
       seq0 + "[0].control_attitude_nlpd", "control_attitude_nlpd has no command before it", "control_attitude_nlpd"},
      {"control frequency out of range", {{"control_frequency: 10", "control_frequency: 30"}},
       "spheres[0].init.control_frequency", "value 30 is out of range [1, 25]", "30"},
      {"two PADS masters", {{"  - id: 2\n", kMaster2}}, "spheres[1].pads_master",
       "only one sphere can be the PADS master (sphere 1 already is; 4.3.10 rule 3)", "true", 1},
      {"sphere listed twice", {{"  - id: 2", "  - id: 1"}}, "spheres[1].id", "sphere 1 is listed twice", "1\n    tests"},
      {"unknown ground command", {{"cmd: power_on", "cmd: power_up"}}, "ground[0].cmd",
       "'power_up' is not one of: power_on, enable, begin_test, abort, power_off", "power_up"},
      {"begin_test of a missing test", {{"begin_test, test: 1}", "begin_test, test: 7}"}}, "ground[1].test",
       "sphere 1 has no test 7", "7}"},
      {"ground commands out of order", {{"{at: 0.0, cmd: power_on}", "{at: 9.0, cmd: power_on}"}}, "ground[1].at",
       "ground commands must be in time order (the previous one is at 9 s)", "5.0"},
      {"plugin file not found", {{"plugins: []", "plugins: [nothere.so]"}}, "plugins[0]", "nothere.so': no such file",
       "nothere.so"},
      {"plugin without the entry symbol", {{"plugins: []", std::string("plugins: [") + SPHERES_TEST_PLUGIN_NO_ENTRY + "]"}},
       "plugins[0]", "does not export spheres_register_modules", SPHERES_TEST_PLUGIN_NO_ENTRY},
      {"plugin ABI mismatch", {{"plugins: []", std::string("plugins: [") + SPHERES_TEST_PLUGIN_ABI + "]"}}, "plugins[0]",
       "built for SCI ABI version 999, this program has version 2", SPHERES_TEST_PLUGIN_ABI},
  };
  REQUIRE(cases.size() >= 25);
  std::set<std::string> distinct;
  for (const Case& c : cases) {
    INFO(c.what);
    distinct.insert(c.what);
    const std::string text = apply(kBase, c.edits);
    test::TempFile f("malformed.yaml", text);
    Builtins b;
    sci::PluginLoader loader;
    bool threw = false;
    try {
      sci::load_table(f.path(), b.registry, loader);
    } catch (const config::ConfigError& e) {
      threw = true;
      INFO("error: " << e.what());
      CHECK(e.where().file == f.path());
      CHECK(e.key_path() == c.key);
      CHECK(e.message().find(c.message) != std::string::npos);
      REQUIRE(e.where().line > 0);
      if (!c.at.empty()) {
        const std::size_t pos = find_nth(text, c.at, c.occurrence);
        REQUIRE(pos != std::string::npos);
        CHECK(e.where().line == line_at(text, pos));
        CHECK(e.where().column == column_at(text, pos));
      }
      // One line "file:line:col: key.path: message".
      const std::string prefix = f.path() + ":" + std::to_string(e.where().line) + ":" + std::to_string(e.where().column) + ": ";
      CHECK(std::string(e.what()).rfind(prefix, 0) == 0);
      REQUIRE(std::string(e.what()).find('\n') == std::string::npos);
    }
    CHECK(threw);
  }
  REQUIRE(distinct.size() == cases.size());
}

TEST_CASE("nested repeats of an empty body are refused at once, not expanded 200^4 times", "[sci][table][errors]") {
  // Four levels of count 200 around an empty list used to make 1.6e9 passes that added no
  // maneuver, so the 200-maneuver cap never fired (validate still ran after 120 s).
  std::string text = "format: spheres/1\nname: nest\nspheres:\n  - id: 1\n    tests:\n      - test: 1\n        maneuvers:\n";
  std::string indent = "          ";
  for (int level = 0; level < 4; ++level) {
    text += indent + "- repeat: {for: v" + std::to_string(level) + ", count: 200}\n" + indent + "  maneuvers:\n";
    indent += "    ";
  }
  text += indent + "[]\n";
  test::TempFile f("nested.yaml", text);
  Builtins b;
  sci::PluginLoader loader;
  try {
    sci::load_table(f.path(), b.registry, loader);
    FAIL("the table loaded");
  } catch (const config::ConfigError& e) {
    INFO(e.what());
    REQUIRE(e.message().find("expected a non-empty list of maneuvers to repeat") != std::string::npos);
    REQUIRE(e.key_path() == "spheres[0].tests[0].maneuvers[0].maneuvers[0].maneuvers[0].maneuvers[0].maneuvers");
  }
  // The same nesting around one maneuver stops at the 201st maneuver.
  text.replace(text.rfind("[]"), 2, "- {name: m, sequence: [terminate_nreps: {count: 1}]}");
  test::TempFile g("nested_one.yaml", text);
  try {
    sci::load_table(g.path(), b.registry, loader);
    FAIL("the table loaded");
  } catch (const config::ConfigError& e) {
    INFO(e.what());
    REQUIRE(e.message().find("more than 200 maneuvers in this test after repeat expansion") != std::string::npos);
  }
}

TEST_CASE("commas inside a function call are arguments: ${min(1, 5)} is one number", "[sci][table][errors]") {
  Builtins b;
  sci::PluginLoader loader;
  test::TempFile f("min.yaml", apply(kBase, {{"gain_pos: 2.0", "gain_pos: \"${min(1, 5)}\""}}));
  const sci::Plan plan = sci::load_table(f.path(), b.registry, loader);
  const sci::ModuleSpec& pd = plan.sphere(1)->test(1)->maneuvers[0].modules[2];
  REQUIRE(pd.name == "control_position_pd");
  REQUIRE(pd.params.real("gain_pos") == 1.0);
}
