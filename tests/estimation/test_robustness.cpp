// Robustness of both PADS filters: echoes at 5 % of receptions, one beacon blocked
// for 10 s, IMU samples missing for 0.5 s — the errors stay within 3× the clean run's RMS and recover
// within 5 s — and degenerate input (no valid measurement, one face only, coplanar beacons, NaN or
// negative times of flight) never yields NaN or a crash.
//
// Runs: tests/data/pads_drift.yaml (2 cm/s drift, 10°/s spin) with the plant's default noise, 30 s,
// global updates at 2 Hz, the filter starting from the volume centre. "Clean RMS" is the same run
// (same seed) without the disturbance, over t ∈ [5 s, 30 s). "Stay within": every 1-s window of the
// disturbed run has an RMS ≤ 3 × clean RMS (position and attitude). "Recover within 5 s": from 5 s
// after the disturbance ends, the RMS over the rest of the run is ≤ 1.5 × the clean run's over the
// same interval.
#include <cmath>
#include <limits>

#include <catch2/catch.hpp>

#include "pads_harness.hpp"
#include "spheres/estimation/thesis_steps.hpp"

using namespace spheres;
using estimation::FilterKind;

namespace {

constexpr double kRun = 30.0, kHz = 2.0, kSettle = 5.0;

struct Outcome {
  std::vector<test::ErrorSample> errors;
  std::vector<estimation::UpdateReport> reports;
};

Outcome fly(FilterKind kind, const std::function<void(plant::PlantScenario&)>& edit_scenario,
            const std::function<void(test::PadsHarness&)>& setup) {
  plant::PlantScenario sc = test::pads_scenario("pads_drift.yaml");
  if (edit_scenario) edit_scenario(sc);
  plant::Plant p(sc);
  auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
  est->initialize(test::rough_start(sc.testbed), 0);
  test::PadsHarness h(p, *est);
  if (setup) setup(h);
  h.run(kRun, kHz);
  return {h.errors, h.reports};
}

bool all_finite(const Outcome& o) {
  for (const auto& e : o.errors)
    if (!e.finite || !std::isfinite(e.position) || !std::isfinite(e.attitude)) return false;
  return !o.errors.empty();
}

// The disturbance lasts [d0, d1); checks "stay within 3× clean RMS" and "recover within 5 s".
void check_disturbed(FilterKind kind, const Outcome& clean, const Outcome& hit, double d0, double d1) {
  REQUIRE(all_finite(hit));
  for (auto field : {&test::ErrorSample::position, &test::ErrorSample::attitude}) {
    const double clean_rms = test::rms(clean.errors, kSettle, kRun, field);
    const double worst = test::worst_window(hit.errors, kSettle, kRun, 1.0, field);
    const double after_clean = test::rms(clean.errors, d1 + 5.0, kRun, field);
    const double after_hit = test::rms(hit.errors, d1 + 5.0, kRun, field);
    INFO(estimation::filter_name(kind) << (field == &test::ErrorSample::position ? " position" : " attitude")
                                       << ": clean RMS " << clean_rms << ", worst 1-s window " << worst
                                       << ", after recovery " << after_hit << " vs clean " << after_clean
                                       << " (disturbance " << d0 << "–" << d1 << " s)");
    CHECK(worst <= 3.0 * clean_rms);
    if (d1 + 5.0 < kRun) CHECK(after_hit <= 1.5 * after_clean);
  }
}

}  // namespace

TEST_CASE("robustness: echoes at 5 % of receptions", "[estimation][robustness]") {
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    const Outcome clean = fly(kind, nullptr, nullptr);
    const Outcome hit = fly(kind, [](plant::PlantScenario& sc) { sc.ultrasound.echo_rate = 0.05; }, nullptr);
    check_disturbed(kind, clean, hit, 0.0, kRun);
    int rejected = 0;
    for (const auto& r : hit.reports) rejected += r.ranges_rejected;
    CHECK(rejected > 0);
  }
}

TEST_CASE("robustness: one beacon blocked for 10 s", "[estimation][robustness]") {
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    const Outcome clean = fly(kind, nullptr, nullptr);
    const Outcome hit = fly(kind, nullptr, [](test::PadsHarness& h) {
      h.tamper = [](hal::TofFrame& f, double t) {
        if (t >= 10.0 && t < 20.0) f.valid[2].fill(0);  // beacon 3 hears nothing
      };
    });
    check_disturbed(kind, clean, hit, 10.0, 20.0);
  }
}

TEST_CASE("robustness: IMU samples missing for 0.5 s", "[estimation][robustness]") {
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    const Outcome clean = fly(kind, nullptr, nullptr);
    const Outcome hit = fly(kind, nullptr, [](test::PadsHarness& h) {
      h.drop_imu = [](double t) { return t >= 12.2 && t < 12.7; };
    });
    check_disturbed(kind, clean, hit, 12.2, 12.7);
  }
}

// --- degenerate input ---------------------------------------------------------------------------

namespace {

bool finite_state(const estimation::Estimator& e) {
  const State& s = e.state();
  return s.position.allFinite() && s.velocity.allFinite() && s.attitude.v.allFinite() && s.rate.allFinite() &&
         std::fabs(s.attitude.norm() - 1.0) < 1e-9 && e.position_covariance().allFinite();
}

// Flies pads_drift.yaml for `seconds`, frames edited by `tamper`; checks the state after every call.
Outcome fly_checked(FilterKind kind, double seconds, const std::function<void(hal::TofFrame&, double)>& tamper,
                    const std::function<void(plant::PlantScenario&)>& edit = nullptr) {
  plant::PlantScenario sc = test::pads_scenario("pads_drift.yaml");
  if (edit) edit(sc);
  plant::Plant p(sc);
  auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
  est->initialize(test::rough_start(sc.testbed), 0);
  test::PadsHarness h(p, *est);
  h.tamper = tamper;
  bool ok = true;
  h.after_update = [&](const estimation::UpdateReport&) { ok = ok && finite_state(*est); };
  h.run(seconds, kHz);
  REQUIRE(ok);
  return {h.errors, h.reports};
}

}  // namespace

TEST_CASE("degenerate input: no valid measurement", "[estimation][robustness][degenerate]") {
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    const auto sc = test::pads_scenario("pads_drift.yaml");
    // A fresh filter and an empty frame.
    auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
    est->initialize(test::rough_start(sc.testbed), 0);
    const estimation::UpdateReport r = est->update(hal::TofFrame{});
    REQUIRE_FALSE(r.accepted);
    REQUIRE(r.ranges_used == 0);
    REQUIRE(r.status == estimation::UpdateStatus::NotAcquired);
    REQUIRE(finite_state(*est));
    REQUIRE((est->state().position - test::rough_start(sc.testbed).position).norm() == 0.0);
    // Never a measurement: the filter never acquires and dead-reckons, finite.
    const Outcome none = fly_checked(kind, 10.0, [](hal::TofFrame& f, double) { f.valid = {}; });
    REQUIRE(all_finite(none));
    for (const auto& rep : none.reports) REQUIRE_FALSE(rep.accepted);
    // Acquired, then the measurements stop for 10 s.
    const Outcome gap = fly_checked(kind, 15.0, [](hal::TofFrame& f, double t) {
      if (t >= 3.0) f.valid = {};
    });
    REQUIRE(all_finite(gap));
    REQUIRE(gap.reports.front().accepted);
    REQUIRE(gap.reports.back().status == estimation::UpdateStatus::NoMeasurements);
  }
}

TEST_CASE("degenerate input: one face only", "[estimation][robustness][degenerate]") {
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    // Every transmitter heard on one face only (the one with the most receptions), from the start…
    auto one_face = [](hal::TofFrame& f) {
      for (auto& faces : f.valid) {
        std::size_t best = 0;
        for (std::size_t k = 1; k < faces.size(); ++k)
          if (__builtin_popcount(faces[k]) > __builtin_popcount(faces[best])) best = k;
        for (std::size_t k = 0; k < faces.size(); ++k)
          if (k != best) faces[k] = 0;
      }
    };
    REQUIRE(all_finite(fly_checked(kind, 10.0, [&](hal::TofFrame& f, double) { one_face(f); })));
    // … and after a normal acquisition: still finite, and not lost.
    const Outcome later = fly_checked(kind, 15.0, [&](hal::TofFrame& f, double t) {
      if (t >= 3.0) one_face(f);
    });
    REQUIRE(all_finite(later));
    REQUIRE(test::rms(later.errors, 3.0, 15.0, &test::ErrorSample::position) < 0.05);
  }
}

TEST_CASE("degenerate input: coplanar beacons", "[estimation][robustness][degenerate]") {
  // All five beacons on the ceiling plane z = 2 m, pointing at the volume centre: the rough
  // multilateration of step 7 has a mirror solution above the ceiling and a rank-deficient linear part.
  auto ceiling = [](plant::PlantScenario& sc) {
    const Vec3 centre(1.0, 1.0, 1.0);
    const Vec3 spots[5] = {{0.2, 0.2, 2.0}, {1.8, 0.3, 2.0}, {1.7, 1.8, 2.0}, {0.3, 1.7, 2.0}, {1.0, 1.0, 2.0}};
    for (std::size_t j = 0; j < 5; ++j) {
      sc.testbed.beacons[j].position = spots[j];
      sc.testbed.beacons[j].pointing = (centre - spots[j]).normalized();
    }
  };
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    const Outcome o = fly_checked(kind, 15.0, nullptr, ceiling);
    REQUIRE(all_finite(o));
  }
  // Step 7 directly: four coplanar beacons, noise-free distances — the solution below the plane.
  const auto sc = test::pads_scenario("pads_drift.yaml");
  const VehicleModel& v = sc.spheres[0].vehicle;
  estimation::Transmitters tx = estimation::Transmitters::from_testbed(sc.testbed);
  const Vec3 r(0.8, 1.1, 1.2);
  estimation::FacePairs pairs;
  estimation::EpochPoses poses;
  for (int j = 0; j < 4; ++j) {
    tx.position[j] = Vec3(0.2 + 1.6 * (j % 2), 0.2 + 1.6 * (j / 2), 2.0);
    // A pair on face +z seeing beacon j: s + ρ μ must reach the beacon (body = global here).
    estimation::FacePair& p = pairs.pair[j][4];
    const Vec3 d = tx.position[j] - r - v.faces[4].center;
    p.valid = true;
    p.mu = d.normalized();
    p.center_range = d.norm();
  }
  tx.known[4] = false;
  const auto rough = estimation::rough_position(pairs, v, tx, poses, Vec3::Zero(), Vec3(1.0, 1.0, 1.0));
  REQUIRE(rough.ok);
  REQUIRE((rough.r - r).norm() < 1e-6);
}

TEST_CASE("degenerate input: NaN, infinite and negative times of flight", "[estimation][robustness][degenerate]") {
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    int n = 0;
    const Outcome o = fly_checked(kind, 15.0, [&n](hal::TofFrame& f, double t) {
      const double bad[] = {std::numeric_limits<double>::quiet_NaN(), -0.003, -1e300,
                            std::numeric_limits<double>::infinity(), 1e300, 0.0};
      for (int tx = 0; tx < hal::kTransmitters; ++tx)
        for (int k = 0; k < hal::kFaces; ++k)
          for (int r = 0; r < hal::kReceiversPerFace; ++r) {
            // Every frame after 5 s: a third of the receptions are garbage; one frame all of them.
            const bool all = t > 9.9 && t < 10.1;
            if (((tx + k + r + n) % 3 == 0 || all) && t > 5.0) {
              f.tof[tx][k][r] = bad[(tx + k + r + n) % 6];
              f.valid[tx][k] = static_cast<std::uint8_t>(f.valid[tx][k] | (1U << r));
            }
          }
      ++n;
    });
    REQUIRE(all_finite(o));
    int rejected = 0;
    for (std::size_t i = 10; i < o.reports.size(); ++i) rejected += o.reports[i].ranges_rejected;
    REQUIRE(rejected > 100);
    REQUIRE(test::rms(o.errors, 11.0, 15.0, &test::ErrorSample::position) < 0.02);
  }
}
