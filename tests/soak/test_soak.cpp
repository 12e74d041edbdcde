// The soak: three spheres for many simulated hours in lockstep (`sphere_sim bench soak`), run by
// `cmake/spheres.sh soak [HOURS]` (default 24; .ci/run flies a short one). Labelled `soak`: not in
// the quick suite. The resident set stays flat (≤ 1 % growth from the first hour's end to the
// last), every counter keeps step with the clock, the telemetry stays within the run's estimate,
// and the spheres still fly: every maneuver, the estimate with the truth, off the walls.
#include <cstdlib>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"

#ifndef SPHERE_SIM_EXE
#error "SPHERE_SIM_EXE must be defined by the build"
#endif

namespace {

double soak_hours() {
  const char* s = std::getenv("SPHERES_SOAK_HOURS");
  const double h = s ? std::atof(s) : 24.0;
  return h >= 1.0 ? h : 1.0;
}

}  // namespace

TEST_CASE("soak: three spheres for hours in lockstep keep memory flat, counters in step, telemetry within its estimate",
          "[soak]") {
  const double hours = soak_hours();
  const std::string cmd = std::string(SPHERE_SIM_EXE) + " bench soak --json --spheres 3 --hours " + std::to_string(hours);
  const auto r = spheres::test::run_command(cmd + " 2>/dev/null");
  INFO(cmd << "\n" << r.out);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  REQUIRE(j["sim_seconds"].get<double>() == Approx(hours * 3600.0).margin(0.01));
  const auto& rss = j["rss_bytes_per_hour"];
  REQUIRE(rss.size() >= static_cast<std::size_t>(hours));
  const double first = rss.front().get<double>(), last = rss.back().get<double>();
  CHECK(last <= 1.01 * first);
  CHECK(j["rss_ok"].get<bool>());
  // One propulsion job per millisecond: what a 32-bit or a stalled counter would break.
  for (const auto& s : j["per_sphere"]) {
    INFO("sphere " << s["id"]);
    CHECK(s["propulsion_jobs"].get<double>() == Approx(hours * 3600.0 * 1000.0).margin(2.0));
    CHECK(s["maneuvers_run"].get<int>() >= static_cast<int>(hours * 4) - 1);  // a maneuver change every 900 s
    CHECK(s["tracking_dropped"].get<int>() == 0);
    // The flight held: the estimate stayed within 0.1 m of the truth (the harness's divergence
    // judge) and the sphere off the walls. With the thesis filter's biased gyro rates a 24 h hold
    // failed both after 12 h (bench_soak.cpp); the soak flies the MEKF.
    CHECK_FALSE(s["estimator_diverged"].get<bool>());
    CHECK_FALSE(s["left_volume"].get<bool>());
    CHECK(s["estimation_error_max_m"].get<double>() < 0.1);
  }
  CHECK(j["pads_filter"].get<std::string>() == "mekf");
  CHECK(j["flight_ok"].get<bool>());
  CHECK(j["counters_consistent"].get<bool>());
  CHECK(j["telemetry_bytes"].get<double>() > 0.0);
  CHECK(j["telemetry_bytes"].get<double>() <= j["telemetry_estimate_bytes"].get<double>());
  CHECK(r.exit_code == 0);
}
