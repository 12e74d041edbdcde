// The simulation judges every sphere with the truth it has (the flight software cannot): a run
// whose estimator diverged, whose sphere left the volume or ended far from its target does not
// report success (a run never reports success for a sphere that is lost).
#include <algorithm>
#include <string>

#include <catch2/catch.hpp>

#include "../support/config_error.hpp"
#include "scenario_support.hpp"

using namespace spheres;

namespace {

// exec_hold.yaml with values set at key paths (sphere_sim run --set), as a user would vary it.
sim::SimOptions hold_with(std::initializer_list<const char*> sets) {
  sim::SimOptions o = test::lockstep_options(test::data_table("exec_hold.yaml"));
  for (const char* s : sets) o.overrides.push_back(config::parse_override(s));
  return o;
}

bool has_failure(const sim::SimSummary& s, const std::string& words) {
  return std::any_of(s.failures.begin(), s.failures.end(),
                     [&](const std::string& f) { return f.find(words) != std::string::npos; });
}

}  // namespace

TEST_CASE("a run that flies well exits 0 with no failures", "[executive][judgement]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_hold.yaml")));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.exit_code == 0);
  REQUIRE(sum.failures.empty());
  REQUIRE_FALSE(sum.spheres[0].estimator_diverged);
  REQUIRE(sum.spheres[0].estimation_error_max_m < 0.1);
}

TEST_CASE("an estimate that stays 0.3 m off the truth is judged diverged and the run fails", "[executive][judgement]") {
  // No IR flashes: PADS can never correct the initial estimate, 0.3 m off the true position.
  sim::Simulation s(hold_with({"spheres[0].init.position=[1.28, 1.02, 1.0]", "pads={global_rate: 0}"}));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.spheres[0].tests_completed == 1);  // the flight software thinks all went well
  REQUIRE(sum.spheres[0].estimator_diverged);
  // At least the initial 0.28 m; more by what dead reckoning on the IMU alone drifts over the hold
  // (its biases, a draw of the seed: 0.05 m to 0.13 m on the realisations seen).
  REQUIRE(sum.spheres[0].estimation_error_max_m >= 0.28);
  REQUIRE(sum.spheres[0].estimation_error_max_m < 0.6);
  REQUIRE(sum.exit_code == 1);
  REQUIRE(has_failure(sum, "sphere 1: estimator diverged"));
  REQUIRE(sum.spheres[0].final_position_error_m > 0.2);  // it flew to where it believed the target was
  REQUIRE(has_failure(sum, "sphere 1: ended 0."));  // ... m from its target (the figure above)
  REQUIRE(sim::to_json(sum)["run"]["exit_code"] == 1);
}

TEST_CASE("a sphere whose true centre reaches a wall is judged to have left the volume", "[executive][judgement]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_leave.yaml")));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.spheres[0].left_volume);
  REQUIRE(sum.exit_code == 1);
  REQUIRE(has_failure(sum, "sphere 1: left the test volume"));
}

TEST_CASE("simulation.target_tolerance sets how close to its target a sphere must end", "[executive][judgement]") {
  sim::Simulation s(hold_with({"simulation.target_tolerance=0.0001"}));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.completed);
  REQUIRE(sum.spheres[0].final_position_error_m > 0.0001);  // nobody holds a tenth of a millimetre
  REQUIRE(sum.exit_code == 1);
  REQUIRE(has_failure(sum, "sphere 1: ended"));
  REQUIRE(has_failure(sum, "(tolerance 0.000 m)"));

  const auto e = test::expect_config_error([&] { sim::Simulation x(hold_with({"simulation.target_tolerance=-1"})); });
  REQUIRE(std::string(e.what()).find("simulation.target_tolerance") != std::string::npos);
}
