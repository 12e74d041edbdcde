// The seven terminators (4.3.5, B.3.3) on a fake context.
#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;

TEST_CASE("terminate_elapsed and terminate_clock compare maneuver and test time", "[sci][terminator]") {
  Builtins b;
  FakeSphere s;
  auto elapsed = b.make("terminate_elapsed", {{"time", {0.3}}});
  auto clock = b.make("terminate_clock", {{"time", {5.0}}});
  s.test_time = 4.0;
  for (int k = 0; k < 3; ++k) {  // 0.0, 0.1, 0.2: not yet
    s.out.terminate = false;
    s.run(*elapsed);
    REQUIRE_FALSE(s.out.terminate);
    s.maneuver_time += 0.1;  // summed like the control interrupt does: 0.1 + 0.1 + 0.1
  }
  REQUIRE(s.maneuver_time != 0.3);  // floating point: 0.30000000000000004
  s.run(*elapsed);
  REQUIRE(s.out.terminate);
  REQUIRE(s.out.next_maneuver == sci::kNextManeuver);

  s.out.terminate = false;
  s.run(*clock);  // test time 4.0 < 5.0
  REQUIRE_FALSE(s.out.terminate);
  s.test_time = 5.0;
  REQUIRE(s.run(*clock) == sci::kWriteTermination);
  REQUIRE(s.out.terminate);
}

TEST_CASE("terminate_hold_vel / terminate_hold_pos need the bound held continuously", "[sci][terminator]") {
  Builtins b;
  for (const bool velocity : {true, false}) {
    INFO((velocity ? "hold_vel" : "hold_pos"));
    auto hold = b.make(velocity ? "terminate_hold_vel" : "terminate_hold_pos", {{"threshold", {0.02}}, {"hold_time", {1.0}}});
    hold->reset();
    FakeSphere s;
    auto set_error = [&](double e) {
      s.out.error.velocity = Vec3(velocity ? e : 0.5, 0, 0);
      s.out.error.position = Vec3(velocity ? 0.5 : e, 0, 0);  // the other one far outside: ignored
    };
    // t = 0.0 .. 0.5 inside, 0.6 outside (restart), 0.7 .. 1.6 inside → terminate at 1.7.
    int terminated_step = -1;
    for (int k = 0; k <= 20 && terminated_step < 0; ++k) {
      s.maneuver_time = 0.1 * k;
      set_error(k == 6 ? 0.021 : 0.015 * (k % 2 ? 1.0 : -1.0));
      s.out.terminate = false;
      s.run(*hold);
      if (s.out.terminate) terminated_step = k;
    }
    REQUIRE(terminated_step == 17);
    // reset() forgets the timer (the reference re-initialises heldTime at maneuverTime == 0).
    hold->reset();
    s.maneuver_time = 5.0;
    set_error(0.0);
    s.out.terminate = false;
    s.run(*hold);
    REQUIRE_FALSE(s.out.terminate);
  }
}

TEST_CASE("terminate_nreps ends after n executions of the sequence", "[sci][terminator]") {
  Builtins b;
  auto n = b.make("terminate_nreps", {{"count", {4}}});
  FakeSphere s;
  n->reset();
  for (int k = 1; k <= 4; ++k) {
    s.out.terminate = false;
    s.run(*n);
    REQUIRE(s.out.terminate == (k == 4));
  }
  n->reset();
  s.out.terminate = false;
  s.run(*n);
  REQUIRE_FALSE(s.out.terminate);
}

TEST_CASE("terminate_commanded acts on send_terminate at the commanded time (fake radio)", "[sci][terminator][radio]") {
  Builtins b;
  FakeSphere one, two;
  one.id = 1;
  two.id = 2;
  one.shared.participants = two.shared.participants = 0b110;
  auto send = b.make_when("send_terminate", "start", {{"sphere", {2}}, {"maneuver", {5}}, {"delay", {1.0}}});
  auto cmd = b.make("terminate_commanded");
  send->reset();
  cmd->reset();
  one.test_time = 10.0;
  one.run(*send);
  REQUIRE(one.out.outbox.size() == 1);
  deliver(one, {&two});
  REQUIRE(two.shared.commanded.valid);
  REQUIRE(two.shared.commanded.test_time == Approx(11.0));  // ctrl.testTime + delayTime

  two.test_time = 10.5;
  two.run(*cmd);
  REQUIRE_FALSE(two.out.terminate);
  two.test_time = 11.0;
  two.run(*cmd);
  REQUIRE(two.out.terminate);
  REQUIRE(two.out.next_maneuver == 5);
  REQUIRE(two.out.consumed_command);
  sci::after_step(two.out, 2, two.maneuver, two.shared);
  REQUIRE_FALSE(two.shared.commanded.valid);  // "don't force until commanded again"
  // Later steps of the same maneuver stay terminated (a later delay_termination may hold it).
  two.out = {};
  two.run(*cmd);
  REQUIRE(two.out.terminate);
  REQUIRE(two.out.next_maneuver == 5);
  // The next maneuver starts clean.
  cmd->reset();
  two.out = {};
  two.run(*cmd);
  REQUIRE_FALSE(two.out.terminate);
}

TEST_CASE("terminate_ready waits for every participant's signal_ready (fake radio)", "[sci][terminator][radio]") {
  Builtins b;
  FakeSphere s1, s2, s3;
  s1.id = 1;
  s2.id = 2;
  s3.id = 3;
  for (FakeSphere* s : {&s1, &s2, &s3}) s->shared.participants = 0b1110;
  auto ready2 = b.make_when("signal_ready", "start");
  auto ready3 = b.make_when("signal_ready", "start");
  auto ready1 = b.make_when("signal_ready", "start");
  auto wait1 = b.make("terminate_ready");
  for (auto* m : {ready1.get(), ready2.get(), ready3.get(), wait1.get()}) m->reset();

  s2.run(*ready2);
  deliver(s2, {&s1, &s3});
  s1.run(*wait1);
  REQUIRE_FALSE(s1.out.terminate);  // 1 and 3 not ready
  s3.run(*ready3);
  deliver(s3, {&s1, &s2});
  s1.run(*wait1);
  REQUIRE_FALSE(s1.out.terminate);  // sphere 1 itself has not signalled
  // Sphere 1 signals in this step: the ready flag counts for itself at once.
  s1.run(*ready1);
  s1.run(*wait1);
  REQUIRE(s1.out.terminate);
  REQUIRE(s1.shared.ready_mask == 0b1100);
  deliver(s1, {&s2, &s3});
  REQUIRE(s1.shared.ready_mask == 0b1110);
  REQUIRE(s2.shared.ready_mask == 0b1110);  // its own bit since it sent its Ready
}
