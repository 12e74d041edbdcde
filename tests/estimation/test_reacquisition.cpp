// Re-acquisition after a lost estimate. With `acquire: false` a filter trusts the
// state given to initialize(); when that is 0.2 m off, step 6's expected-range gate (10 cm, Section
// 3.5) throws away every range and the reference's filter is blind for good (before this work the
// thesis filter ended 0.33–0.74 m off in 3 of these 6 runs at 0.2 m and in all at 0.5 m; the MEKF
// settled 0.14–0.42 m off in 4 of 6 at 0.5 m, using a quarter of the ranges). Both filters now
// restart from the memoryless fix of steps 1–10 after a few unusable updates in a row, and count it.
#include <cmath>

#include <catch2/catch.hpp>

#include "pads_harness.hpp"
#include "spheres/estimation/lost_estimate.hpp"
#include "spheres/estimation/thesis_filter.hpp"

using namespace spheres;
using estimation::FilterKind;
using test::ErrorSample;

namespace {

struct Outcome {
  std::vector<ErrorSample> errors;
  std::vector<estimation::UpdateReport> reports;
  std::uint64_t reacquisitions = 0;
};

/// A filter with acquire: false, started `offset` metres from the truth (otherwise exact), 30 s at 1 Hz.
Outcome fly_offset(FilterKind kind, const char* scenario, int seed, double offset, estimation::PadsConfig cfg) {
  plant::PlantScenario sc = test::pads_scenario(scenario);
  sc.seed = static_cast<std::uint64_t>(seed);
  plant::Plant p(sc);
  cfg.filter = kind;
  cfg.acquire = false;
  auto est = estimation::make_estimator(cfg, sc.spheres[0].vehicle, sc.testbed, 1);
  State s = p.truth(1).state();
  s.position += offset * Vec3(1.0, -0.6, 0.4).normalized();
  est->initialize(s, 0);
  REQUIRE(est->acquired());
  REQUIRE(est->reacquisitions() == 0);
  test::PadsHarness h(p, *est);
  h.run(30.0, 1.0);
  return {h.errors, h.reports, est->reacquisitions()};
}

double worst(const std::vector<ErrorSample>& e, double t0) {
  double w = 0.0;
  for (const ErrorSample& s : e)
    if (s.t >= t0) w = std::max(w, s.position);
  return w;
}

}  // namespace

TEST_CASE("re-acquisition: a filter started 0.2 m or 0.5 m off with acquire: false recovers to < 2 cm",
          "[estimation][reacquisition]") {
  for (const char* scenario : {"pads_drift.yaml", "pads_two_spheres.yaml"}) {
    for (const double offset : {0.2, 0.5}) {
      for (const int seed : {1, 2, 3}) {
        for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
          const Outcome o = fly_offset(kind, scenario, seed, offset, test::pads_config(kind));
          // Judged from 15 s on (15 updates at 1 Hz): the thesis filter restarts after 3 unusable
          // updates, the mekf after 4, and both converge within a few more; at 0.2 m the mekf
          // may also pull itself in without a restart, which takes up to ~12 updates.
          const double w = worst(o.errors, 15.0);
          INFO(scenario << " " << estimation::filter_name(kind) << " offset " << offset << " m seed " << seed
                        << ": worst position error after 15 s " << w << " m, re-acquisitions " << o.reacquisitions);
          CHECK(w < 0.02);
          // The thesis filter cannot use a single range 0.2 m off (step 6): it must have restarted.
          if (kind == FilterKind::Thesis) CHECK(o.reacquisitions >= 1);
          // At 0.5 m the mekf settles where only some ranges fit; it restarts too.
          if (kind == FilterKind::Mekf && offset == 0.5) CHECK(o.reacquisitions >= 1);
          CHECK(o.reacquisitions <= 2);
        }
      }
    }
  }
}

TEST_CASE("re-acquisition: the thesis filter restarts after exactly reacquire_after unusable updates",
          "[estimation][reacquisition][thesis]") {
  for (const int n : {2, 3, 5}) {
    estimation::PadsConfig cfg = test::pads_config(FilterKind::Thesis);
    cfg.thesis.reacquire_after = n;
    const Outcome o = fly_offset(FilterKind::Thesis, "pads_drift.yaml", 1, 0.2, cfg);
    INFO("reacquire_after " << n);
    // Updates 1..n are unusable (step 6 drops everything); the n-th restarts from the memoryless fix.
    for (int k = 0; k < n - 1; ++k) CHECK(o.reports[static_cast<std::size_t>(k)].status == estimation::UpdateStatus::NoMeasurements);
    CHECK(o.reports[static_cast<std::size_t>(n - 1)].status == estimation::UpdateStatus::Acquired);
    CHECK(o.reacquisitions == 1);
  }
}

TEST_CASE("re-acquisition: a healthy filter never restarts, and a blocked view is not a loss", "[estimation][reacquisition]") {
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    SECTION("started at the truth, echoes at 5 %, 60 s at 2 Hz") {
      plant::PlantScenario sc = test::pads_scenario("pads_drift.yaml");
      sc.ultrasound.echo_rate = 0.05;
      plant::Plant p(sc);
      auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
      est->initialize(test::rough_start(sc.testbed), 0);
      test::PadsHarness h(p, *est);
      h.run(30.0, 2.0);
      REQUIRE(h.reports.front().status == estimation::UpdateStatus::Acquired);
      REQUIRE(est->reacquisitions() == 0);
    }
    SECTION("every beacon but two blocked for 10 s") {
      plant::PlantScenario sc = test::pads_scenario("pads_drift.yaml");
      plant::Plant p(sc);
      auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
      est->initialize(test::rough_start(sc.testbed), 0);
      test::PadsHarness h(p, *est);
      h.tamper = [](hal::TofFrame& f, double t) {
        if (t > 5.0 && t < 15.0)
          for (int b = 2; b < hal::kBeacons; ++b) f.valid[static_cast<std::size_t>(b)].fill(0);
      };
      h.run(30.0, 2.0);
      REQUIRE(est->reacquisitions() == 0);
      REQUIRE(test::rms(h.errors, 20.0, 30.0, &ErrorSample::position) < 0.01);
    }
  }
}

TEST_CASE("a lost filter holds its position in the room at rest, holds the thrusters' ground, and acquires again",
          "[estimation][reacquisition][lost]") {
  // 20 s without a single time of flight (every frame emptied) while the x accelerometer reads
  // 0.5 m/s² too much: dead reckoning alone would put the estimate 0.5·0.5·20² = 100 m away. Past
  // the walls (+0.25 m) the filter declares itself lost and holds inside the volume, at rest; when
  // the beacons come back it acquires again from the memoryless fix.
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    plant::PlantScenario sc = test::pads_scenario("pads_drift.yaml");
    plant::Plant p(sc);
    auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
    est->initialize(test::rough_start(sc.testbed), 0);
    test::PadsHarness h(p, *est);
    const auto blind = [](double t) { return t >= 5.0 && t < 25.0; };
    h.tamper_imu = [&](hal::ImuSample& s, double t) {
      if (blind(t)) s.accel[0] += 0.5;
    };
    h.tamper = [&](hal::TofFrame& f, double t) {
      if (blind(t)) f.valid = {};
    };
    h.run(5.0, 4.0);
    REQUIRE(est->acquired());
    REQUIRE(!est->lost());
    bool lost_seen = false;
    double lost_at = -1.0;
    for (int k = 0; k < 200; ++k) {  // 5..25 s in 0.1 s steps
      h.run(0.1, 4.0);
      const double t = 5.0 + 0.1 * (k + 1);
      if (est->lost() && !lost_seen) lost_at = t;
      lost_seen = lost_seen || est->lost();
      const Vec3 r = est->state().position;
      INFO("t = " << t << " s: estimate " << r.transpose());
      // Never farther out than the walls plus the margin plus one IMU interval's run.
      for (int i = 0; i < 3; ++i) {
        REQUIRE(r[i] >= sc.testbed.volume_min[i] - estimation::kBeyondWalls - 0.05);
        REQUIRE(r[i] <= sc.testbed.volume_max[i] + estimation::kBeyondWalls + 0.05);
      }
      if (est->lost()) {
        REQUIRE(est->state().velocity.norm() == 0.0);
        REQUIRE(sc.testbed.inside(r, -1e-9));  // held inside the volume
      }
    }
    INFO("lost at " << lost_at << " s");
    REQUIRE(lost_seen);
    // From about 1 m inside the wall at 0.25 m/s² more each second: past the margin within 4 s.
    REQUIRE(lost_at < 10.0);
    REQUIRE(est->lost());  // nothing to acquire from while blind
    h.run(15.0, 4.0);      // the beacons are back
    REQUIRE(!est->lost());
    REQUIRE(est->acquired());
    REQUIRE(est->reacquisitions() >= 1);
    REQUIRE(worst(h.errors, 35.0) < 0.02);
  }
}
