// The reference's examples flown end to end (4.4.1, 4.4.2) and the three-sphere formation of
// config/tests/example3_triangle.yaml, in lockstep, with their outcomes asserted.
#include <algorithm>
#include <cmath>
#include <map>

#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/plant/plant.hpp"
#include "spheres/math/constants.hpp"

using namespace spheres;

namespace {


Vec3 truth_position(const exec::TelemetryRecord& r) { return {r.truth[0], r.truth[1], r.truth[2]}; }
Quaternion truth_attitude(const exec::TelemetryRecord& r) { return {r.truth[6], r.truth[7], r.truth[8], r.truth[9]}; }
Vec3 error_position(const exec::TelemetryRecord& r) { return {r.error[0], r.error[1], r.error[2]}; }

// Records of one maneuver of a test, in time order.
std::vector<exec::TelemetryRecord> maneuver(const std::vector<exec::TelemetryRecord>& rec, int m) {
  std::vector<exec::TelemetryRecord> out;
  for (const auto& r : rec)
    if ((r.flags & exec::kFlagTestRunning) && r.maneuver == m) out.push_back(r);
  return out;
}

void check_example1(const std::string& table, const Vec3& hold, const Vec3& goal) {
  sim::Simulation s(test::lockstep_options(table));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.completed);
  REQUIRE(sum.spheres[0].maneuvers_run == 3);
  const auto& rec = s.memory(1).records;

  // Maneuver 1 ends after holding within 2 cm for 3 s (terminate_hold_pos 0.02, 3.0).
  const auto m1 = maneuver(rec, 1);
  REQUIRE(m1.size() > 30);
  const double end1 = m1.back().time;
  for (const auto& r : m1)
    if (r.time >= end1 - 3.0 + 0.05) {
      REQUIRE(error_position(r).norm() <= 0.02 + 1e-9);           // what the terminator saw
      REQUIRE((truth_position(r) - hold).norm() < 0.03);            // and where it really was
    }
  // Maneuver 2 turns 90° about z and holds it for 10 s.
  const auto m2 = maneuver(rec, 2);
  REQUIRE(m2.back().time - m2.front().time == Approx(10.0).margin(0.15));
  const Quaternion turned = from_axis_angle(Vec3::UnitZ(), kPi / 2);
  REQUIRE(rotation_angle(attitude_error(turned, truth_attitude(m2.back()))) * 180 / kPi < 5.0);
  REQUIRE(rotation_angle(attitude_error(Quaternion::identity(), truth_attitude(m2.front()))) * 180 / kPi < 5.0);
  // Maneuver 3 moves to the goal and holds within 1 cm for 2 s; that ends the test.
  const auto m3 = maneuver(rec, 3);
  const double end3 = m3.back().time;
  for (const auto& r : m3)
    if (r.time >= end3 - 2.0 + 0.05) REQUIRE(error_position(r).norm() <= 0.01 + 1e-9);
  REQUIRE((truth_position(m3.back()) - goal).norm() < 0.02);
  REQUIRE(sum.spheres[0].final_position_error_m < 0.02);
  // Test done: velocity nulled, then control and thrusters disabled.
  REQUIRE(sum.spheres[0].velocity_nulled);
  REQUIRE_FALSE(s.vehicle(1).thrusters_enabled());
  REQUIRE(s.plant().thrusters(1).valve_mask() == 0);
  // Residual velocity when the nulling ended (on the lab table the tilt makes it drift afterwards).
  const exec::TelemetryRecord* last_nulling = nullptr;
  for (const auto& r : rec)
    if (r.flags & exec::kFlagTestDone) last_nulling = &r;
  REQUIRE(last_nulling != nullptr);
  REQUIRE(Vec3(last_nulling->truth[3], last_nulling->truth[4], last_nulling->truth[5]).norm() < 0.012);
}

}  // namespace

TEST_CASE("example 1 (4.4.1): waypoints, hold, 90° turn, translate, test done", "[executive][example][example1]") {
  check_example1(test::config_table("example1_waypoints.yaml"), Vec3(1.0, 1.0, 1.0), Vec3(1.10, 0.80, 0.90));
}

TEST_CASE("example 1 on the 1-g lab table", "[executive][example][example1][lab]") {
  check_example1(test::config_table("example1_waypoints_lab.yaml"), Vec3(0.60, 0.60, 0.30), Vec3(0.70, 0.45, 0.30));
}

TEST_CASE("example 2 (4.4.2): formation rotation, gain 0 tracks worst", "[executive][example][example2]") {
  sim::Simulation s(test::lockstep_options(test::config_table("example2_formation.yaml")));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.completed);
  REQUIRE(sum.exit_code == 0);
  // The follower's mean tracking error per gain: the circling maneuvers 2, 4, …, 12.
  const auto& follower = sum.spheres.at(1);
  std::map<int, double> err;
  for (const auto& t : follower.tracking)
    if (t.maneuver % 2 == 0) err[t.maneuver] = t.mean_position_error_m;
  REQUIRE(err.size() == 6);
  const double worst = std::max_element(err.begin(), err.end(), [](auto& a, auto& b) { return a.second < b.second; })->second;
  REQUIRE(err.at(2) == worst);               // gain 0: no position feedback at all
  REQUIRE(err.at(2) > 2.0 * err.at(12));     // and much worse than the highest gain
  // The leader flies the 0.5 m circle about (1, 1, 1) with its 72 s period; the follower is π behind.
  const auto lead = maneuver(s.memory(1).records, 12), foll = maneuver(s.memory(2).records, 12);
  REQUIRE(lead.back().time - lead.front().time == Approx(72.0).margin(0.2));
  std::size_t checked = 0;
  for (std::size_t i = 0; i < std::min(lead.size(), foll.size()); i += 50) {
    const Vec3 a = truth_position(lead[i]) - Vec3(1, 1, 1), b = truth_position(foll[i]) - Vec3(1, 1, 1);
    if (lead[i].maneuver_time < 10.0) continue;  // let the follower settle onto the circle
    REQUIRE(std::hypot(a.x(), a.y()) == Approx(0.5).margin(0.05));
    const double phase = std::atan2(a.y(), a.x()) - std::atan2(b.y(), b.x());
    REQUIRE(std::fabs(std::remainder(phase, 2 * kPi)) == Approx(kPi).margin(0.25));
    ++checked;
  }
  REQUIRE(checked > 10);
  // circle_z_lag dates the leader's shared state by the radio header's spheresTime (B.2.3): the
  // follower's target stands π behind where the leader's estimate is at that instant, on average
  // within 1° (with the age clamped to 1 s for want of a time stamp it was 4.4–4.9°).
  std::map<double, const exec::TelemetryRecord*> lead_at;
  for (const auto& r : s.memory(1).records) lead_at[r.time] = &r;
  double sum_dev = 0.0;
  int n_dev = 0;
  for (const auto& r : s.memory(2).records) {
    if (r.phase != exec::Phase::Test || r.maneuver % 2 != 0 || r.maneuver_time < 1.0) continue;
    const auto it = lead_at.find(r.time);
    if (it == lead_at.end() || it->second->maneuver != r.maneuver) continue;
    const double target_angle = std::atan2(r.target[1] - 1.0, r.target[0] - 1.0);
    const double leader_angle = std::atan2(it->second->estimate[1] - 1.0, it->second->estimate[0] - 1.0);
    sum_dev += std::fabs(std::remainder(target_angle - leader_angle - kPi, 2 * kPi));
    ++n_dev;
  }
  REQUIRE(n_dev > 1000);
  INFO("mean |follower target angle - leader estimate angle - pi| = " << sum_dev / n_dev * 180 / kPi << " deg");
  REQUIRE(sum_dev / n_dev * 180.0 / kPi <= 1.0);
  // wait_for_all starts every circle together (within radio latency and a control period).
  for (int m = 2; m <= 12; m += 2)
    REQUIRE(maneuver(s.memory(1).records, m).front().time ==
            Approx(maneuver(s.memory(2).records, m).front().time).margin(0.25));
}

TEST_CASE("example 2 on the 1-g lab table: both spheres stay on the table, gain 0 tracks worst",
          "[executive][example][example2][lab]") {
  sim::Simulation s(test::lockstep_options(test::config_table("example2_formation_lab.yaml")));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.completed);
  REQUIRE(sum.exit_code == 0);
  const Testbed& tb = s.plant().scenario().testbed;
  for (const auto& sp : sum.spheres) {
    REQUIRE(sp.tests_completed == 1);
    REQUIRE_FALSE(sp.left_volume);
    REQUIRE_FALSE(sp.estimator_diverged);
    REQUIRE(sp.velocity_nulled);
    // On the table at the end, clear of its edges by more than the shell.
    REQUIRE(tb.inside(s.plant().truth(sp.id).position, 0.105));
  }
  std::map<int, double> err;
  for (const auto& t : sum.spheres.at(1).tracking)
    if (t.maneuver % 2 == 0) err[t.maneuver] = t.mean_position_error_m;
  REQUIRE(err.size() == 6);
  for (const auto& [m, e] : err)
    if (m != 2) REQUIRE(err.at(2) > e);  // gain 0: the table's tilt pulls the follower off
}

TEST_CASE("the shipped examples exit 0: no sphere lost, every one near its target", "[executive][example]") {
  for (const char* t : {"example1_waypoints.yaml", "example1_waypoints_lab.yaml", "example3_triangle.yaml"}) {
    sim::Simulation s(test::lockstep_options(test::config_table(t)));
    const sim::SimSummary sum = s.run();
    INFO(t << ": " << sim::to_json(sum).dump(1));
    REQUIRE(sum.exit_code == 0);
    REQUIRE(sum.failures.empty());
  }
}

TEST_CASE("example 3: three spheres, send_terminate and force_terminate", "[executive][example][example3]") {
  sim::Simulation s(test::lockstep_options(test::config_table("example3_triangle.yaml")));
  const sim::SimSummary sum = s.run();
  INFO(sim::to_json(sum).dump(1));
  REQUIRE(sum.completed);
  for (int id = 1; id <= 3; ++id) REQUIRE(sum.spheres[static_cast<std::size_t>(id - 1)].tests_completed == 1);
  // send_terminate: the followers leave maneuver 2 together with the leader (0.5 s after it said so).
  const double leader_end2 = maneuver(s.memory(1).records, 3).front().time;
  for (int id = 2; id <= 3; ++id)
    REQUIRE(maneuver(s.memory(id).records, 3).front().time == Approx(leader_end2).margin(0.25));
  // force_terminate: the followers' test ends when the leader's does, long before their 120 s timeout.
  const double leader_done = maneuver(s.memory(1).records, 3).back().time;
  for (int id = 2; id <= 3; ++id) {
    const auto m3 = maneuver(s.memory(id).records, 3);
    REQUIRE(m3.back().time == Approx(leader_done).margin(0.3));
    REQUIRE(m3.back().maneuver_time < 100.0);
  }
  // After half a turn the three stand at π, 5π/3 and π/3 on the circle.
  const double expect[4] = {0, kPi, 5 * kPi / 3, kPi / 3};
  for (int id = 1; id <= 3; ++id) {
    const Vec3 p = s.plant().truth(id).position - Vec3(1, 1, 1);
    REQUIRE(std::fabs(std::remainder(std::atan2(p.y(), p.x()) - expect[id], 2 * kPi)) < 0.1);
    REQUIRE(std::hypot(p.x(), p.y()) == Approx(0.4).margin(0.03));
  }
}
