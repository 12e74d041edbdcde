// Parameters built in code (make_params: tests, the SCI's own housekeeping maneuvers) follow each
// type's rules exactly as a table's parameters do: the same refusals, in the same words as the
// table errors of test_sci_table_errors.cpp, which a table user sees.
#include <catch2/catch.hpp>

#include "sci_fixtures.hpp"

using namespace spheres;

namespace {

std::string refusal(const sci::Registry& r, const std::string& module,
                    const std::vector<std::pair<std::string, std::vector<double>>>& given) {
  const auto info = r.find(module);
  REQUIRE(info);
  try {
    (void)sci::make_params(*info, given);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("make_params refuses what a table refuses, in the table's words", "[sci][params]") {
  test::Builtins b;
  const auto& r = b.registry;
  using Catch::Contains;
  // Real: the declared range (hold_time of terminate_hold_pos is 0 .. 86400 s).
  CHECK_THAT(refusal(r, "terminate_hold_pos", {{"threshold", {0.01}}, {"hold_time", {-3.0}}}),
             Contains("terminate_hold_pos: parameter 'hold_time': value -3 is out of range [0, 86400]"));
  // Vector: its size.
  CHECK_THAT(refusal(r, "regulate_specified", {{"position", {1.0, 1.0}}}), Contains("expected a list of 3 numbers, got 2"));
  // Quaternion: unit length, |q| written as the table writes it.
  CHECK_THAT(refusal(r, "regulate_specified", {{"position", {1, 1, 1}}, {"quaternion", {0, 0, 0.5, 1}}}),
             Contains("quaternion must have unit length (|q| = 1.118033989)"));
  // IntegerList: range per element, no repeats.
  CHECK_THAT(refusal(r, "thrusters_timed", {{"thrusters", {1, 4, 13}}, {"on_time", {1.0}}}),
             Contains("parameter 'thrusters' [2]: value 13 is out of range [1, 12]"));
  CHECK_THAT(refusal(r, "thrusters_timed", {{"thrusters", {1, 4, 4}}, {"on_time", {1.0}}}), Contains("4 is listed twice"));
  CHECK_THAT(refusal(r, "thrusters_timed", {{"thrusters", {1.5}}, {"on_time", {1.0}}}), Contains("expected an integer, got 1.5"));
  // A scalar where one number is due, and a missing or unknown parameter.
  CHECK_THAT(refusal(r, "terminate_hold_pos", {{"threshold", {0.01}}, {"hold_time", {1.0, 2.0}}}), Contains("expected one value, got 2"));
  CHECK_THAT(refusal(r, "thrusters_timed", {{"thrusters", {1}}}), Contains("missing parameter 'on_time'"));
  CHECK_THAT(refusal(r, "thrusters_timed", {{"thrusterz", {1}}}), Contains("unknown parameter 'thrusterz'"));
}

TEST_CASE("make_params accepts what a table accepts and stores it as the table does", "[sci][params]") {
  test::Builtins b;
  const auto info = b.registry.find("regulate_specified");
  REQUIRE(info);
  // A quaternion a little off unit length (within 1e-6) is stored normalised, as from a table.
  const double s = 1.0 + 5e-7;
  const sci::ParamValues p = sci::make_params(*info, {{"position", {1, 1, 1}}, {"quaternion", {0, 0, 0, s}}});
  const Quaternion q = p.quaternion("quaternion");
  CHECK(q.q4() == Approx(1.0).epsilon(1e-15));
  CHECK(q.q1() == 0.0);
}
