// Located YAML reading: each error names file, 1-based line and column, and the key path.
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>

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
  REQUIRE(std::string(e.what()) == "/nonexistent/v.yaml: cannot open file: No such file or directory");
}

TEST_CASE("nearest names rank by edit distance", "[config]") {
  const auto near = spheres::config::nearest_names("thrst", {"thrust", "mass", "thrusters", "inertia"});
  REQUIRE(near.size() >= 1);
  REQUIRE(near[0] == "thrust");
  REQUIRE(spheres::config::nearest_names("zzzzzz", {"mass"}).empty());
}

TEST_CASE("only regular files of at most 16 MiB are read: devices, FIFOs, directories and huge files are refused", "[config]") {
  // `validate /dev/zero` once grew to 6.6 GB in 8 s; a FIFO would block forever.
  auto refused = [](const std::string& path) { return spheres::test::expect_config_error([&] { Node::load_file(path); }); };
  for (const char* dev : {"/dev/zero", "/dev/null", "/dev/urandom"}) {
    INFO(dev);
    const ConfigError e = refused(dev);
    REQUIRE(e.where().file == dev);
    REQUIRE(e.message() == "not a regular file");
  }
  REQUIRE(refused("/tmp").message() == "not a regular file");
  spheres::test::TempFile dir_probe("probe.yaml", "a: 1\n");
  const std::string fifo = dir_probe.path() + ".fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  REQUIRE(refused(fifo).message() == "not a regular file");  // returns: the open does not wait for a writer
  ::unlink(fifo.c_str());
  REQUIRE(refused(dir_probe.path() + ".absent").message().find("cannot open file: No such file") == 0);
  // At the limit a file is read; one byte more is refused with the sizes.
  std::string big = "a: 1\n#";
  big.resize(Node::kMaxFileBytes - 1, 'x');
  big += "\n";
  REQUIRE(big.size() == Node::kMaxFileBytes);
  spheres::test::TempFile at_limit("big.yaml", big);
  REQUIRE(Node::load_file(at_limit.path()).at("a").as_double() == 1.0);
  big += "\n";
  spheres::test::TempFile over("bigger.yaml", big);
  const ConfigError e = refused(over.path());
  REQUIRE(e.message() == "file too large (16777217 bytes; the limit is 16777216)");
}

TEST_CASE("an error stays one line and sends no control character to the terminal, whatever the table holds", "[config]") {
  // A newline in a value once broke the one-line contract; an ESC reached the terminal raw.
  const Node root = Node::load_string("a: \"x\\ny\\u001b[31mred\\tz\\u007f\"\n", "odd\nname.yaml");
  const ConfigError e = spheres::test::expect_config_error([&] { root.at("a").as_double(); });
  const std::string what = e.what();
  INFO(what);
  for (const char c : what) REQUIRE(static_cast<unsigned char>(c) >= 0x20);
  REQUIRE(what.find(R"(odd\nname.yaml:1:4: a: )") == 0);
  REQUIRE(what.find(R"(x\ny\x1b[31mred\tz\x7f)") != std::string::npos);
  REQUIRE(e.message().find("x\ny") != std::string::npos);  // the raw text is still there for programs
  REQUIRE(spheres::config::one_line("plain text / ü") == "plain text / ü");
}

TEST_CASE("as_double reads every number as yaml-cpp's own conversion does", "[config]") {
  // as_double has a quick path (std::from_chars) beside yaml-cpp's stream conversion: both must give
  // the same double, bit for bit, and whatever the quick path does not take must fail or pass as
  // before. The reference is yaml-cpp's YAML::Node::as<double>() on the same scalar.
  const char* numbers[] = {"0", "-0", "0.1", "1e-5", "1E5", "-2.5e+3", ".5", "5.", "-.25", "3.141592653589793238",
                           "123456789012345678901234567890", "2.2250738585072014e-308", "9.99e299",
                           "+1.5", "0.30000000000000004", "9007199254740993", "1e-400"};
  for (const char* text : numbers) {
    INFO(text);
    const YAML::Node y = YAML::Load(std::string("v: ") + text)["v"];
    const double want = y.as<double>();
    const Node n = Node::load_string(std::string("v: ") + text, "n.yaml");
    const double got = n.at("v").as_double();
    REQUIRE(std::memcmp(&got, &want, sizeof got) == 0);
    const Node list = Node::load_string(std::string("v: [") + text + ", 1]", "n.yaml");
    const double in_list = list.at("v").as_vector(2)[0];
    REQUIRE(std::memcmp(&in_list, &want, sizeof in_list) == 0);
  }
  // Not numbers, or not ones a configuration may hold: each fails with the key named.
  const char* rejected[] = {"1e400", "4.9e-324", "0x10", "1.5e", "1_000", "inf", "nan", ".inf", "'1.5'", "!!str 2"};
  for (const char* text : rejected) {
    INFO(text);
    const Node n = Node::load_string(std::string("v: ") + text, "n.yaml");
    const ConfigError e = spheres::test::expect_config_error([&] { n.at("v").as_double(); });
    REQUIRE(e.key_path() == "v");
    const Node list = Node::load_string(std::string("v: [1, ") + text + "]", "n.yaml");
    const ConfigError el = spheres::test::expect_config_error([&] { list.at("v").as_vector(2); });
    REQUIRE(el.key_path() == "v[1]");
  }
  // Out of range on the quick path: the message names the range, as before.
  const Node r = Node::load_string("v: [0.5, 2.5]", "n.yaml");
  const ConfigError er = spheres::test::expect_config_error([&] { r.at("v").as_vector(2, Range::closed(0.0, 1.0)); });
  REQUIRE(er.key_path() == "v[1]");
  REQUIRE(er.message().find("out of range [0, 1]") != std::string::npos);
}
