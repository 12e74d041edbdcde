// The estimators survive a wall contact. Example 1's sphere starts at 0.4 m/s towards the +x wall
// (the flight software, powered at t = 0, believes it at rest): it hits the wall within a second
// and bounces. The accelerometers integrate the impact on top of a velocity that was never right,
// so the filters' velocity is off by the whole 0.4 m/s, every later range is gated out, and —
// before the restart from the memoryless fixes' velocity (fix_velocity.hpp) — both filters
// re-acquired every few seconds for the rest of the run with the same wrong velocity (99 restarts,
// estimate up to 1.6 m off, the test never done). Now: one restart, then the estimate follows the
// truth within 3 cm and the test completes.
#include <algorithm>
#include <cmath>

#include <catch2/catch.hpp>
#include <yaml-cpp/yaml.h>

#include "../support/temp_file.hpp"
#include "scenario_support.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

TEST_CASE("after a wall contact both filters re-acquire once, follow the truth and complete the test",
          "[executive][wall_contact]") {
  YAML::Node doc = YAML::LoadFile(test::config_table("example1_waypoints.yaml"));
  YAML::Node truth = doc["spheres"][0]["true_initial_state"];
  truth["position"] = std::vector<double>{1.6, 1.05, 1.0};
  truth["velocity"] = std::vector<double>{0.4, 0.0, 0.0};
  YAML::Emitter e;
  e << doc;
  test::TempFile table("wall_contact.yaml", e.c_str());
  for (const auto f : {estimation::FilterKind::Thesis, estimation::FilterKind::Mekf}) {
    INFO("filter " << estimation::filter_name(f));
    sim::SimOptions o = test::lockstep_options(table.path());
    o.filter = f;
    sim::Simulation s(o);
    // The contact: the true shell reaches the wall (x = 2 m − 0.105 m) within the first second.
    double touched_at = -1.0;
    for (int ms = 1; ms <= 2000 && touched_at < 0.0; ++ms) {
      s.advance(1);
      if (s.plant().truth(1).position.x() > 1.894) touched_at = ms * 1e-3;
    }
    REQUIRE(touched_at > 0.0);
    // From 10 s on, sampled every 0.5 s while the test flies, the estimate stays with the truth.
    s.advance(static_cast<hal::Millis>(std::lround((10.0 - touched_at) * 1000.0)));
    double worst = 0.0;
    for (int k = 0; k < 60; ++k) {
      s.advance(500);
      worst = std::max(worst, (s.vehicle(1).estimate().position - s.plant().truth(1).position).norm());
    }
    CHECK(worst < 0.03);
    const sim::SimSummary sum = s.run();
    INFO(sim::to_json(sum).dump(1));
    CHECK(sum.spheres[0].reacquisitions >= 1);
    CHECK(sum.spheres[0].reacquisitions <= 2);
    CHECK(sum.spheres[0].tests_completed == 1);
    CHECK(sum.spheres[0].final_position_error_m < 0.05);
  }
}
