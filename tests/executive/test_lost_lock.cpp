// Three spheres whose initial estimates are 0.2 m off (no acquisition), seeds 1–5, both filters:
// every one of the 15 sphere-runs per filter converges onto the truth and stays there (the thesis
// filter re-acquires from its memoryless fix when its updates keep failing), and the simulation's
// judgement with the truth agrees (the thesis filter recovers from lost lock).
#include <catch2/catch.hpp>

#include "scenario_support.hpp"

using namespace spheres;

TEST_CASE("three spheres 0.2 m off, seeds 1-5: every sphere-run converges with either filter", "[executive][lost_lock]") {
  for (const auto f : {estimation::FilterKind::Thesis, estimation::FilterKind::Mekf}) {
    int converged = 0;
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      sim::SimOptions o = test::lockstep_options(test::data_table("exec_offset_three.yaml"));
      o.filter = f;
      o.seed = seed;
      sim::Simulation s(o);
      const sim::SimSummary sum = s.run();
      INFO("filter " << estimation::filter_name(f) << ", seed " << seed << "\n" << sim::to_json(sum).dump(1));
      for (const auto& sp : sum.spheres) {
        CHECK_FALSE(sp.estimator_diverged);
        CHECK_FALSE(sp.left_volume);
        CHECK(sp.estimation_position_rms_m < 0.05);
        if (!sp.estimator_diverged && !sp.left_volume) ++converged;
      }
      CHECK(sum.exit_code == 0);
    }
    INFO("filter " << estimation::filter_name(f));
    REQUIRE(converged == 15);
  }
}
