// config::Documents: a run's files parsed once, ahead, with Node::load_file's values and errors.
#include <catch2/catch.hpp>

#include "../support/config_error.hpp"
#include "../support/temp_file.hpp"
#include "spheres/config/documents.hpp"

using spheres::config::ConfigError;
using spheres::config::Documents;
using spheres::config::Node;

TEST_CASE("a prefetched file reads as load_file reads it, and is parsed once", "[config][documents]") {
  const spheres::test::TempFile f("docs_a.yaml", "a: 1.5\nb:\n  c: [1, 2, 3]\n");
  Documents docs;
  docs.prefetch(f.path());
  docs.prefetch(f.path());  // known already: no second parse
  REQUIRE(docs.parses() == 1);
  const Node direct = Node::load_file(f.path());
  const Node got = docs.load(f.path());
  REQUIRE(got.at("a").as_double() == direct.at("a").as_double());
  REQUIRE(got.at("b").at("c").as_vec3() == direct.at("b").at("c").as_vec3());
  REQUIRE(got.at("b").at("c").location().str() == direct.at("b").at("c").location().str());
  REQUIRE(got.file() == f.path());
  // The same document again: the tree handed out before, not a new parse of a changed file.
  std::ofstream(f.path()) << "a: 2.5\n";
  REQUIRE(docs.load(f.path()).at("a").as_double() == 1.5);
  REQUIRE(docs.parses() == 1);
  REQUIRE(Node::load_file(f.path()).at("a").as_double() == 2.5);
}

TEST_CASE("a file loaded without a prefetch is parsed then and kept", "[config][documents]") {
  const spheres::test::TempFile f("docs_b.yaml", "x: 3\n");
  Documents docs;
  REQUIRE(docs.parses() == 0);
  REQUIRE(docs.load(f.path()).at("x").as_int(0, 9) == 3);
  REQUIRE(docs.parses() == 1);
  REQUIRE(spheres::config::load_document(f.path(), &docs).at("x").as_int(0, 9) == 3);
  REQUIRE(docs.parses() == 1);
  REQUIRE(spheres::config::load_document(f.path(), nullptr).at("x").as_int(0, 9) == 3);
}

TEST_CASE("a prefetch never throws, and load gives load_file's error, every time", "[config][documents]") {
  const spheres::test::TempFile bad("docs_bad.yaml", "a: [1, 2\nb: 3\n");
  const std::string missing = bad.path() + ".missing";
  const ConfigError want_bad = spheres::test::expect_config_error([&] { Node::load_file(bad.path()); });
  const ConfigError want_missing = spheres::test::expect_config_error([&] { Node::load_file(missing); });
  Documents docs;
  REQUIRE_NOTHROW(docs.prefetch(bad.path()));
  REQUIRE_NOTHROW(docs.prefetch(missing));
  for (int round = 0; round < 2; ++round) {
    const ConfigError e = spheres::test::expect_config_error([&] { docs.load(bad.path()); });
    REQUIRE(std::string(e.what()) == want_bad.what());
    REQUIRE(e.where().line == want_bad.where().line);
    const ConfigError m = spheres::test::expect_config_error([&] { docs.load(missing); });
    REQUIRE(std::string(m.what()) == want_missing.what());
  }
  // Not prefetched and failing: the error is kept too.
  Documents later;
  const ConfigError e1 = spheres::test::expect_config_error([&] { later.load(missing); });
  const ConfigError e2 = spheres::test::expect_config_error([&] { later.load(missing); });
  REQUIRE(std::string(e1.what()) == e2.what());
  REQUIRE(later.parses() == 1);
}

TEST_CASE("documents dropped unread are waited for, not leaked", "[config][documents]") {
  const spheres::test::TempFile f("docs_c.yaml", "k: v\n");
  for (int i = 0; i < 20; ++i) {
    Documents docs;
    docs.prefetch(f.path());
    REQUIRE(docs.parses() == 1);
  }  // each destructor waits for its parse: nothing runs on after it (ASan/LSan would see a leak)
  Documents docs;
  docs.prefetch(f.path());
  REQUIRE(docs.load(f.path()).at("k").as_string() == "v");
}
