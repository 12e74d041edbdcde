// Gyro saturation through the whole system (the requirement: gyro saturation is handled): the attitude
// module's rate limit keeps a shipped 180° slew inside the gyros' range, and an open-loop spin-up
// past the range is flagged in telemetry and survived by both filters (Euler's equations with the
// thrusters' torque while saturated, the global updates afterwards).
#include <cmath>

#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/plant/plant.hpp"
#include "spheres/math/constants.hpp"

using namespace spheres;

namespace {


double attitude_error_deg(const exec::TelemetryRecord& r) {
  const Quaternion e(r.estimate[6], r.estimate[7], r.estimate[8], r.estimate[9]);
  const Quaternion t(r.truth[6], r.truth[7], r.truth[8], r.truth[9]);
  return rotation_angle(attitude_error(e, t)) * 180.0 / kPi;
}

sim::SimOptions options(const char* table, estimation::FilterKind f) {
  sim::SimOptions o = test::lockstep_options(test::data_table(table));
  o.filter = f;
  return o;
}

}  // namespace

TEST_CASE("a 180° slew with the shipped gains stays inside the gyro range and PADS tracks it within 10°",
          "[executive][gyro]") {
  for (const auto f : {estimation::FilterKind::Thesis, estimation::FilterKind::Mekf}) {
    sim::Simulation s(options("exec_slew.yaml", f));
    const sim::SimSummary sum = s.run();
    INFO("filter " << (f == estimation::FilterKind::Thesis ? "thesis" : "mekf") << "\n" << sim::to_json(sum).dump(1));
    REQUIRE(sum.spheres[0].tests_completed == 1);
    const double range = s.plant().scenario().spheres[0].vehicle.imu.gyro_range;
    double peak_rate = 0.0, peak_err = 0.0, final_yaw_err = 0.0;
    for (const auto& r : s.memory(1).records) {
      if (!r.has_truth || !(r.flags & exec::kFlagGlobalFix)) continue;
      peak_rate = std::max(peak_rate, std::abs(r.truth[12]));
      peak_err = std::max(peak_err, attitude_error_deg(r));
      if (r.phase == exec::Phase::Test) final_yaw_err = rotation_angle(attitude_error(
          Quaternion(0, 0, 1, 0), Quaternion(r.truth[6], r.truth[7], r.truth[8], r.truth[9]))) * 180.0 / kPi;
    }
    INFO("peak |w_z| " << peak_rate << " rad/s, peak attitude estimation error " << peak_err << " deg");
    REQUIRE(peak_rate > 0.2);            // it did turn briskly …
    REQUIRE(peak_rate < range);          // … and the rate limit kept it inside the gyros' range
    REQUIRE(sum.spheres[0].gyro_saturated_samples == 0);
    REQUIRE(peak_err <= 10.0);
    REQUIRE(final_yaw_err < 10.0);       // it got there
  }
}

TEST_CASE("an open-loop spin-up past the gyro range is flagged and both filters recover within 3°",
          "[executive][gyro]") {
  for (const auto f : {estimation::FilterKind::Thesis, estimation::FilterKind::Mekf}) {
    sim::Simulation s(options("exec_spin.yaml", f));
    const sim::SimSummary sum = s.run();
    INFO("filter " << (f == estimation::FilterKind::Thesis ? "thesis" : "mekf") << "\n" << sim::to_json(sum).dump(1));
    const double range = s.plant().scenario().spheres[0].vehicle.imu.gyro_range;
    const auto& rec = s.memory(1).records;
    double peak_rate = 0.0, back_inside = -1.0;
    int flagged = 0;
    for (const auto& r : rec) {
      if (!r.has_truth) continue;
      peak_rate = std::max(peak_rate, std::abs(r.truth[12]));
      if (r.flags & exec::kFlagGyroSaturated) ++flagged;
      if (back_inside < 0 && peak_rate > range && std::abs(r.truth[12]) < range) back_inside = r.time;
    }
    INFO("peak |w_z| " << peak_rate << " rad/s; back inside the range at t = " << back_inside << " s");
    REQUIRE(peak_rate > 1.2 * range);  // well past the range
    REQUIRE(flagged > 3);              // telemetry says so
    REQUIRE(sum.spheres[0].gyro_saturated_samples > 30);
    REQUIRE(back_inside > 0.0);
    // Two global updates (1 Hz) after the rate is back inside the range the attitude estimate is
    // within 3° of the truth (judged over the following second of coasting).
    int checked = 0;
    for (const auto& r : rec) {
      if (!r.has_truth || r.time < back_inside + 2.0 + 0.1 || r.time > back_inside + 3.1) continue;
      INFO("t = " << r.time << " s");
      REQUIRE(attitude_error_deg(r) <= 3.0);
      ++checked;
    }
    REQUIRE(checked >= 9);
  }
}
