// Located YAML reading: each error names file, 1-based line and column, and the key path.
#include <catch2/catch.hpp>

#include "../support/config_error.hpp"
#include "../support/temp_file.hpp"
#include "spheres/config/yaml_node.hpp"

using spheres::config::ConfigError;
using spheres::config::Node;
using spheres::config::Range;

namespace {

const char* kText =
    "a: 1.5\n"
    "b:\n"
    "  c: [1, 2, 3]\n"
    "  d: hello\n"
    "m: [[1, 2], [3, 4]]\n"
    "n: .nan\n"
    "t: true\n";

}  // namespace

TEST_CASE("values are read with their key paths", "[config]") {
  const Node root = Node::load_string(kText, "x.yaml");
  REQUIRE(root.at("a").as_double() == 1.5);
  REQUIRE(root.at("b").at("c").as_vec3() == spheres::Vec3(1, 2, 3));
  REQUIRE(root.at("b").at("c")[1].path() == "b.c[1]");
  REQUIRE(root.at("b").at("d").as_string() == "hello");
  REQUIRE(root.at("m").as_matrix(2, 2)(1, 0) == 3.0);
  REQUIRE(root.at("t").as_bool());
  REQUIRE_FALSE(root.find("zz").has_value());
  const auto where = root.at("b").at("d").location();
  REQUIRE(where.line == 4);
  REQUIRE(where.column == 6);
}

TEST_CASE("each kind of problem is reported at its place", "[config]") {
  const Node root = Node::load_string(kText, "x.yaml");
  SECTION("missing key: at the parent") {
    const auto e = spheres::test::expect_config_error([&] { root.at("b").at("zz"); });
    REQUIRE(e.key_path() == "b");
    REQUIRE(e.where().line == 3);  // the map under b starts on line 3
    REQUIRE_THAT(e.what(), Catch::Contains("missing required key 'zz'"));
  }
  SECTION("wrong type") {
    const auto e = spheres::test::expect_config_error([&] { root.at("b").at("d").as_double(); });
    REQUIRE(std::string(e.what()) == "x.yaml:4:6: b.d: expected a number, got 'hello'");
  }
  SECTION("out of range") {
    const auto e = spheres::test::expect_config_error([&] { root.at("a").as_double(Range::closed(0.0, 1.0)); });
    REQUIRE(std::string(e.what()) == "x.yaml:1:4: a: value 1.5 is out of range [0, 1]");
  }
  SECTION("non-finite numbers are rejected") {
    const auto e = spheres::test::expect_config_error([&] { root.at("n").as_double(); });
    REQUIRE_THAT(e.what(), Catch::Contains("finite"));
  }
  SECTION("bad vector length and matrix shape") {
    auto e = spheres::test::expect_config_error([&] { root.at("m").as_matrix(3, 2); });
    REQUIRE(e.key_path() == "m");
    REQUIRE_THAT(e.what(), Catch::Contains("3x2 matrix"));
    e = spheres::test::expect_config_error([&] { root.at("m").as_matrix(2, 3); });
    REQUIRE(e.key_path() == "m[0]");
    REQUIRE(e.where().line == 5);
    e = spheres::test::expect_config_error([&] { root.at("b").at("c").as_vector(4); });
    REQUIRE_THAT(e.what(), Catch::Contains("expected a list of 4 numbers, got 3"));
  }
  SECTION("unknown key with a suggestion, at the key itself") {
    const auto e = spheres::test::expect_config_error([&] { root.at("b").expect_keys({"c", "dd"}); });
    REQUIRE(std::string(e.what()) == "x.yaml:4:3: b.d: unknown key 'd' (did you mean c, dd?)");
  }
  SECTION("integers") {
    const auto e = spheres::test::expect_config_error([&] { root.at("a").as_int(0, 10); });
    REQUIRE_THAT(e.what(), Catch::Contains("expected an integer"));
  }
}

TEST_CASE("duplicate keys, syntax errors and missing files", "[config]") {
  auto e = spheres::test::expect_config_error([] { Node::load_string("a: 1\nb: 2\na: 3\n", "d.yaml").expect_keys({"a", "b"}); });
  REQUIRE(e.where().line == 3);
  REQUIRE_THAT(e.what(), Catch::Contains("appears twice"));
  e = spheres::test::expect_config_error([] { Node::load_string("a: [1, 2\nb: 3\n", "s.yaml"); });
  REQUIRE_THAT(e.what(), Catch::StartsWith("s.yaml:") && Catch::Contains("YAML syntax error"));
  e = spheres::test::expect_config_error([] { Node::load_string("- 1\n- 2\n", "l.yaml"); });
  REQUIRE_THAT(e.what(), Catch::Contains("top level"));
  e = spheres::test::expect_config_error([] { Node::load_file("/nonexistent/v.yaml"); });
  REQUIRE(std::string(e.what()) == "/nonexistent/v.yaml: cannot open file");
}

TEST_CASE("nearest names rank by edit distance", "[config]") {
  const auto near = spheres::config::nearest_names("thrst", {"thrust", "mass", "thrusters", "inertia"});
  REQUIRE(near.size() >= 1);
  REQUIRE(near[0] == "thrust");
  REQUIRE(spheres::config::nearest_names("zzzzzz", {"mass"}).empty());
}
