// Overrides by key path (spheres/config/overrides.hpp): values set before a loader reads the
// document, checked and located like values written in the file.
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "../support/config_error.hpp"
#include "spheres/config/overrides.hpp"
#include "spheres/config/yaml_node.hpp"

using spheres::config::ConfigError;
using spheres::config::Node;
using spheres::config::Override;
using spheres::config::Range;
using spheres::config::apply_overrides;
using spheres::config::parse_override;
using spheres::test::expect_config_error;

namespace {

const char* kText =
    "sim: {seed: 2}\n"                                   // line 1
    "spheres:\n"                                         // line 2
    "  - id: 1\n"                                        // line 3
    "    seq:\n"                                         // line 4
    "      - pd: {gain: 2.0, vel: 4.0}\n"                // line 5
    "      - pd: {gain: \"${0.4 * k}\", vel: 4.0}\n"     // line 6
    "    at: [1.0, 2.0, 3.0]\n";                         // line 7

Node load() { return Node::load_string(kText, "t.yaml"); }

}  // namespace

TEST_CASE("an override of a scalar keeps its place in the file", "[config][overrides]") {
  const Node root = load();
  apply_overrides(root, {parse_override("spheres[0].seq[0].pd.gain=0.8")});
  const Node gain = root.at("spheres")[0].at("seq")[0].at("pd").at("gain");
  CHECK(gain.as_double() == 0.8);
  // A bad value is reported where the overridden key is written: line 5, its column.
  apply_overrides(root, {parse_override("spheres[0].seq[0].pd.gain=-1")});
  const ConfigError e = expect_config_error([&] { root.at("spheres")[0].at("seq")[0].at("pd").at("gain").as_double(Range::positive()); });
  CHECK(e.where().file == "t.yaml");
  CHECK(e.where().line == 5);
  CHECK(e.where().column == 20);  // "      - pd: {gain: 2.0": the value starts at column 20
  CHECK(e.key_path() == "spheres[0].seq[0].pd.gain");
  // Untouched neighbours keep their values.
  CHECK(root.at("spheres")[0].at("seq")[0].at("pd").at("vel").as_double() == 4.0);
  CHECK(root.at("sim").at("seed").as_int(0, 100) == 2);
}

TEST_CASE("a number replaces a quoted expression as a plain number", "[config][overrides]") {
  const Node root = load();
  // Quoted, the old value is a string: as_double refuses it.
  CHECK_THROWS_AS(root.at("spheres")[0].at("seq")[1].at("pd").at("gain").as_double(), ConfigError);
  apply_overrides(root, {parse_override("spheres[0].seq[1].pd.gain=1.25")});
  CHECK(root.at("spheres")[0].at("seq")[1].at("pd").at("gain").as_double() == 1.25);
  // A quoted override stays a string, as it would in the file.
  apply_overrides(root, {parse_override("spheres[0].seq[1].pd.gain='1.5'")});
  CHECK_THROWS_AS(root.at("spheres")[0].at("seq")[1].at("pd").at("gain").as_double(), ConfigError);
}

TEST_CASE("lists, maps and new keys", "[config][overrides]") {
  const Node root = load();
  apply_overrides(root, {parse_override("spheres[0].at=[0.5, 0.25, 0.125]")});
  const Node at = root.at("spheres")[0].at("at");
  CHECK(at.as_vec3().isApprox(spheres::Vec3(0.5, 0.25, 0.125)));
  CHECK(at[1].location().line == 7);  // same length: element by element, in place
  apply_overrides(root, {parse_override("spheres[0].at=[1, 2]")});
  const ConfigError e = expect_config_error([&] { root.at("spheres")[0].at("at").as_vec3(); });
  CHECK(e.where().line == 0);  // another shape: no place in the file, the key path says where
  CHECK(e.key_path() == "spheres[0].at");
  // A map merges key by key; the last key of a path may be new.
  apply_overrides(root, {parse_override("spheres[0].seq[0].pd={gain: 3.0, extra: 1}"), parse_override("sim.limit=10")});
  CHECK(root.at("spheres")[0].at("seq")[0].at("pd").at("gain").as_double() == 3.0);
  CHECK(root.at("spheres")[0].at("seq")[0].at("pd").at("vel").as_double() == 4.0);
  CHECK(root.at("spheres")[0].at("seq")[0].at("pd").at("extra").as_int(0, 9) == 1);
  CHECK(root.at("sim").at("limit").as_double() == 10.0);
  // Several overrides apply in order: the last one wins.
  apply_overrides(root, {parse_override("sim.seed=5"), parse_override("sim.seed=7")});
  CHECK(root.at("sim").at("seed").as_int(0, 100) == 7);
}

TEST_CASE("a key path that does not fit the document is located", "[config][overrides]") {
  const Node root = load();
  const ConfigError range = expect_config_error([&] { apply_overrides(root, {parse_override("spheres[3].id=2")}); });
  CHECK(range.where().line == 3);  // the list it indexes
  CHECK(range.key_path() == "spheres");
  CHECK_THAT(range.message(), Catch::Contains("index 3 is out of range") && Catch::Contains("1 element"));
  const ConfigError typo = expect_config_error([&] { apply_overrides(root, {parse_override("spheres[0].sqe[0].pd.gain=1")}); });
  CHECK(typo.key_path() == "spheres[0]");
  CHECK_THAT(typo.message(), Catch::Contains("no key 'sqe'") && Catch::Contains("did you mean seq"));
  const ConfigError not_list = expect_config_error([&] { apply_overrides(root, {parse_override("sim[0]=1")}); });
  CHECK_THAT(not_list.message(), Catch::Contains("not a list"));
  const ConfigError not_map = expect_config_error([&] { apply_overrides(root, {parse_override("spheres.id=1")}); });
  CHECK_THAT(not_map.message(), Catch::Contains("not a map"));
  for (const char* bad : {"a..b=1", "a[=1", "a[x]=1", "[0]=1", "a]=1", "a.=1", "a[0]b=1"}) {
    INFO(bad);
    const ConfigError e = expect_config_error([&] { apply_overrides(root, {parse_override(bad)}); });
    CHECK_THAT(e.message(), Catch::Contains("bad override key path"));
  }
  // Nothing was changed by the failed overrides.
  CHECK(root.at("spheres").size() == 1);
}

TEST_CASE("the text of sphere_sim --set is KEY.PATH=VALUE with a YAML value", "[config][overrides]") {
  const Override o = parse_override("a.b[2]=[1, 2]");
  CHECK(o.key_path == "a.b[2]");
  CHECK(o.value.IsSequence());
  CHECK(o.value.size() == 2);
  CHECK(parse_override("x=a=b").value.Scalar() == "a=b");  // the first '=' splits
  for (const char* bad : {"novalue", "=1", "x=", "x=[1, 2", "x=~"}) {
    INFO(bad);
    CHECK_THROWS_AS(parse_override(bad), std::invalid_argument);
  }
}
