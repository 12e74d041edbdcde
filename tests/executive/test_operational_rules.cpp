// Operational rules of 4.2.4: abort (thrusters off, drift, PADS goes on), leaving the test volume
// (thrusters disabled within one propulsion tick), and radio robustness (malformed packets are
// counted and dropped).
#include <cmath>

#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/executive/radio_protocol.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

TEST_CASE("abort: thrusters off, the sphere drifts, state determination goes on", "[executive][rules]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_abort.yaml")));
  s.advance(6000);  // abort is sent at 6.0 s
  s.advance(300);   // radio latency + one control period
  exec::Vehicle& v = s.vehicle(1);
  REQUIRE(v.report().aborted);
  REQUIRE_FALSE(v.thrusters_enabled());
  const double used = s.plant().thrusters(1).total_valve_open_seconds();
  REQUIRE(used > 0.0);  // it was pushing towards +x before the abort
  // Free drift: the centre of mass keeps its velocity. (The geometric centre circles it: with the
  // tank partly used the centre of mass sits a few µm off it, and the sphere turns.)
  auto com_velocity = [&] {
    const plant::BodyState& b = s.plant().truth(1);
    return Vec3(b.velocity + theta(b.attitude).transpose() * b.rate.cross(b.center_of_mass));
  };
  const Vec3 v0 = com_velocity();
  const State e0 = v.estimate();
  REQUIRE(s.plant().truth(1).position.x() + 2.0 * v0.x() < 2.0 - 0.11);  // the 2 s drift stays clear of the wall
  s.advance(2000);
  REQUIRE(s.plant().thrusters(1).total_valve_open_seconds() == used);  // nothing fired since
  REQUIRE((com_velocity() - v0).norm() < 1e-9);                        // free drift
  REQUIRE(v0.norm() > 0.005);
  // PADS kept going: the estimate followed the drift.
  const State e1 = v.estimate();
  const Vec3 moved_true = v0 * 2.0;
  REQUIRE((e1.position - e0.position - moved_true).norm() < 0.02);
  const sim::SimSummary sum = s.run();
  REQUIRE(sum.exit_code == 1);  // the aborted test never completed
  REQUIRE(sum.spheres[0].tests_completed == 0);
}

TEST_CASE("leaving the test volume disables the thrusters within one propulsion tick", "[executive][rules]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_leave.yaml")));
  exec::Vehicle& v = s.vehicle(1);
  const Testbed& tb = s.plant().scenario().testbed;
  const double margin = 0.5 * s.plant().scenario().spheres[0].vehicle.shell_diameter - 1e-3;
  bool left = false;
  int ticks_after = -1;
  for (int k = 0; k < 30000 && ticks_after < 5; ++k) {
    s.advance(1);
    if (!left && !tb.inside(v.estimate().position, margin)) left = true;
    else if (left) {
      ++ticks_after;
      // The propulsion tick right after the estimate crossed the boundary closed every valve.
      REQUIRE(v.propulsion().mask() == 0);
      REQUIRE_FALSE(v.propulsion().enabled());
      if (ticks_after >= 1) REQUIRE(s.plant().thrusters(1).valve_mask() == 0);  // and the valves obeyed
    }
  }
  REQUIRE(left);
  REQUIRE(v.report().left_volume);
  const double used = s.plant().thrusters(1).total_valve_open_seconds();
  s.advance(3000);
  REQUIRE(s.plant().thrusters(1).total_valve_open_seconds() == Approx(used).margin(0.002));
  // It left during test 1: control is off and the test is over, in the status and in every row
  // written since (idle, test 0, no test flags, the thrusters' latch shown).
  REQUIRE(v.status().phase == exec::Phase::Idle);
  REQUIRE(v.status().test == 0);
  const auto& rows = s.memory(1).records;
  bool tested = false;
  for (const exec::TelemetryRecord& r : rows) tested = tested || r.phase == exec::Phase::Test;
  REQUIRE(tested);
  const exec::TelemetryRecord& last = rows.back();
  REQUIRE(last.phase == exec::Phase::Idle);
  REQUIRE(last.test == 0);
  REQUIRE(last.maneuver == 0);
  REQUIRE((last.flags & (exec::kFlagControlEnabled | exec::kFlagTestRunning | exec::kFlagThrustersEnabled)) == 0);
  REQUIRE((last.flags & exec::kFlagLeftVolume) != 0);
}

TEST_CASE("malformed or truncated radio packets are counted and dropped", "[executive][radio]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_hold.yaml")));
  s.advance(3000);
  exec::Vehicle& v = s.vehicle(1);
  const auto before = v.report().radio_malformed;
  for (int i = 0; i < 50; ++i) {
    hal::RadioPacket p;
    p.channel = hal::Channel::STL;
    p.to_mask = hal::sphere_mask(1);
    p.length = static_cast<std::uint16_t>(i % 7);  // truncated: shorter than any message
    p.payload[0] = static_cast<std::uint8_t>(exec::MsgType::Ground);
    s.plant().ground_send(p);
    s.advance(20);
  }
  hal::RadioPacket bad;  // a known type with the wrong length
  bad.channel = hal::Channel::STL;
  bad.to_mask = hal::sphere_mask(1);
  bad.length = 9;
  bad.payload[0] = static_cast<std::uint8_t>(exec::MsgType::Ground);
  bad.payload[5] = static_cast<std::uint8_t>(sci::GroundCommandType::Abort);
  s.plant().ground_send(bad);
  s.advance(100);
  REQUIRE(v.report().radio_malformed - before == 51);
  REQUIRE_FALSE(v.report().aborted);       // the malformed "abort" did nothing
  REQUIRE(v.status().phase == exec::Phase::StationKeeping);
  const sim::SimSummary sum = s.run();     // and the test still flies to completion
  REQUIRE(sum.completed);
}
