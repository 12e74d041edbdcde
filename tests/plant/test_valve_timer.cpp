// The valve driver's close timers (hal::ValveCommand::open_for_ms): a pulse ends at
// at_ms + open_for_ms with no further command, so a propulsion tick that comes late (a host
// stall) cannot hold a valve open; a command without timers keeps the valve open until the next
// command; the plant's ValveTiming figures (pulses, on-time error, overstay) against the switch
// times worked out by hand.
#include <catch2/catch.hpp>

#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

hal::ValveCommand open_for(hal::Millis at, int thruster, int ms) {
  hal::ValveCommand c{at, static_cast<std::uint16_t>(1U << (thruster - 1)), {}};
  c.open_for_ms[static_cast<std::size_t>(thruster - 1)] = ms;
  return c;
}

void step_to(plant::Plant& p, hal::Millis t) {
  while (p.tick() < t) p.step();
}

}  // namespace

TEST_CASE("a valve's close timer ends its pulse on time with no closing command", "[plant][valves]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  plant::Plant p(sc);
  step_to(p, 10);
  p.hardware(1).set_valves(open_for(10, 1, 25));  // thruster 1 for 25 ms from ms 10
  step_to(p, 200);                                  // the flight software says nothing more
  const auto log = p.valve_log(1);
  REQUIRE(log.size() == 2);
  REQUIRE(log[0].applied_ms == 10);
  REQUIRE(log[0].mask == 0b1);
  REQUIRE(log[1].applied_ms == 35);  // closed by its timer at 10 + 25
  REQUIRE(log[1].commanded_ms == 35);
  REQUIRE(log[1].mask == 0);
  REQUIRE(p.thrusters(1).valve_open_seconds(1) == Approx(0.025).margin(1e-12));
  const plant::ValveTiming& vt = p.valve_timing(1);
  REQUIRE(vt.pulses == 1);
  REQUIRE(vt.timer_closes == 1);
  REQUIRE(vt.max_overstay_ms == 0);
  REQUIRE(vt.max_on_time_error_ms == 0);
}

TEST_CASE("a new command moves an open valve's close, and a command without timers holds it open", "[plant][valves]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  plant::Plant p(sc);
  step_to(p, 10);
  p.hardware(1).set_valves(open_for(10, 2, 20));  // closes at 30 …
  step_to(p, 25);
  p.hardware(1).set_valves(open_for(25, 2, 40));  // … now at 65: held open without a gap
  step_to(p, 100);
  p.hardware(1).set_valves({100, 0b100, {}});      // thruster 3, no timer
  step_to(p, 180);
  p.hardware(1).set_valves({180, 0, {}});
  step_to(p, 300);
  REQUIRE(p.thrusters(1).valve_open_seconds(2) == Approx(0.055).margin(1e-12));  // 10 → 65
  REQUIRE(p.thrusters(1).valve_open_seconds(3) == Approx(0.080).margin(1e-12));  // 100 → 180
  const plant::ValveTiming& vt = p.valve_timing(1);
  REQUIRE(vt.pulses == 2);
  REQUIRE(vt.timer_closes == 1);
  REQUIRE(vt.max_overstay_ms == 0);
}

TEST_CASE("a closing command that reaches the driver late is an overstay and an on-time error", "[plant][valves]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  plant::Plant p(sc);
  step_to(p, 10);
  p.hardware(1).set_valves({10, 0b1, {}});  // no timer: only a command closes it
  step_to(p, 60);
  p.hardware(1).set_valves({50, 0, {}});    // meant for ms 50, applied at 60
  step_to(p, 100);
  const plant::ValveTiming& vt = p.valve_timing(1);
  REQUIRE(vt.pulses == 1);
  REQUIRE(vt.max_overstay_ms == 10);
  REQUIRE(vt.max_on_time_error_ms == 10);  // open 50 ms for a commanded 40
  REQUIRE(vt.on_time_error_ms[10] == 1);
  REQUIRE(vt.on_time_error_percentile_ms(99) == 10.0);
  // The same pulse with its timer armed closes at 50 whatever the late command says.
  plant::Plant q(sc);
  step_to(q, 10);
  q.hardware(1).set_valves(open_for(10, 1, 40));
  step_to(q, 60);
  q.hardware(1).set_valves({50, 0, {}});
  step_to(q, 100);
  REQUIRE(q.valve_timing(1).max_overstay_ms == 0);
  REQUIRE(q.thrusters(1).valve_open_seconds(1) == Approx(0.040).margin(1e-12));
}

TEST_CASE("an opening command that reaches the driver late shifts its pulse whole", "[plant][valves]") {
  // As the propulsion task counts an on-time from the tick that takes it (B.2.4), the close timer
  // counts from the tick its command took effect: meant for ms 10, applied at 20, 30 ms → 20..50.
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  plant::Plant p(sc);
  step_to(p, 20);
  p.hardware(1).set_valves(open_for(10, 4, 30));
  step_to(p, 200);
  const auto log = p.valve_log(1);
  REQUIRE(log.size() == 2);
  REQUIRE(log[0].applied_ms == 20);
  REQUIRE(log[1].applied_ms == 50);
  REQUIRE(p.thrusters(1).valve_open_seconds(4) == Approx(0.030).margin(1e-12));
  REQUIRE(p.valve_timing(1).max_on_time_error_ms == 0);
  REQUIRE(p.valve_timing(1).max_overstay_ms == 0);
  // Held open by a later command that came on time: the pulse keeps its 10 ms shift and lasts
  // exactly the commanded 10 → 70, i.e. 20 → 80 at the valve.
  plant::Plant q(sc);
  step_to(q, 20);
  q.hardware(1).set_valves(open_for(10, 4, 30));
  step_to(q, 30);
  q.hardware(1).set_valves(open_for(30, 4, 40));
  step_to(q, 200);
  REQUIRE(q.valve_log(1).back().applied_ms == 80);
  REQUIRE(q.thrusters(1).valve_open_seconds(4) == Approx(0.060).margin(1e-12));
  REQUIRE(q.valve_timing(1).max_overstay_ms == 0);
  REQUIRE(q.valve_timing(1).max_on_time_error_ms == 0);
}

TEST_CASE("a late opening keeps its whole pulse when the flight software's own count ends it", "[plant][valves]") {
  // The propulsion tick of ms 10 read its clock, stalled 30 ms and only then sent its opening
  // (applied at 40), then its next tick at 41 counted the stall as open time and ended the 25 ms
  // pulse. The driver's timer, which kept the 30 ms shift, ends it at 65: 25 ms at the valve, not 1.
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  plant::Plant p(sc);
  step_to(p, 40);
  p.hardware(1).set_valves(open_for(10, 5, 25));
  step_to(p, 41);
  p.hardware(1).set_valves({41, 0, {}});
  step_to(p, 200);
  const auto log = p.valve_log(1);
  REQUIRE(log.size() == 2);
  REQUIRE(log[0].applied_ms == 40);
  REQUIRE(log[1].applied_ms == 65);
  REQUIRE(log[1].mask == 0);
  REQUIRE(p.thrusters(1).valve_open_seconds(5) == Approx(0.025).margin(1e-12));
  REQUIRE(p.valve_timing(1).pulses == 1);
  REQUIRE(p.valve_timing(1).max_on_time_error_ms == 0);
  REQUIRE(p.valve_timing(1).max_overstay_ms == 0);
  // A close before the commanded one cuts the pulse at once (here: the thrusters disabled at 20
  // of a pulse meant to run 10 → 35), late opening or not.
  plant::Plant q(sc);
  step_to(q, 15);
  q.hardware(1).set_valves(open_for(10, 5, 25));
  step_to(q, 20);
  q.hardware(1).set_valves({20, 0, {}});
  step_to(q, 200);
  REQUIRE(q.valve_log(1).back().applied_ms == 20);
  REQUIRE(q.thrusters(1).valve_open_seconds(5) == Approx(0.005).margin(1e-12));
}
