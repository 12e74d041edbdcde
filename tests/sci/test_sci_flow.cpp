// Maneuver flow control (4.3.6, B.3.4) on a fake context, cross-sphere through a fake radio.
#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;

TEST_CASE("goto_maneuver sets the next maneuver only when terminating", "[sci][flow]") {
  Builtins b;
  FakeSphere s;
  auto go = b.make("goto_maneuver", {{"maneuver", {3}}});
  s.run(*go);
  REQUIRE(s.out.next_maneuver == sci::kNextManeuver);
  s.out.terminate = true;
  REQUIRE(s.run(*go) == sci::kWriteTermination);
  REQUIRE(s.out.next_maneuver == 3);
  REQUIRE(s.out.terminate);
}

TEST_CASE("delay_termination holds the flag down for the delay after it is first raised", "[sci][flow]") {
  Builtins b;
  FakeSphere s;
  auto delay = b.make("delay_termination", {{"delay", {0.5}}});
  delay->reset();
  std::vector<int> flags;
  for (int k = 0; k < 12; ++k) {
    s.maneuver_time = 0.1 * k;
    s.out.terminate = (k == 2);  // the terminator fires once at t = 0.2 only
    s.run(*delay);
    flags.push_back(s.out.terminate);
  }
  // Held down at 0.2 .. 0.6, raised from 0.7 (0.2 + 0.5) for good, as in B.3.4.
  REQUIRE(flags == std::vector<int>{0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1});
}

TEST_CASE("signal_ready sends once per maneuver, at the start or on termination", "[sci][flow][radio]") {
  Builtins b;
  FakeSphere s;
  s.id = 2;
  s.shared.participants = 0b1110;
  auto at_start = b.make_when("signal_ready", "start");
  auto at_end = b.make_when("signal_ready", "terminate");
  at_start->reset();
  at_end->reset();
  s.run(*at_start);
  s.run(*at_end);
  REQUIRE(s.out.outbox.size() == 1);
  const sci::SciMessage& m = s.out.outbox[0];
  REQUIRE(m.type == sci::SciMessage::Ready);
  REQUIRE(m.to_mask == 0b1010);  // SAT1 + SAT2 + SAT3 − comm.ME
  REQUIRE(m.maneuver == s.maneuver);
  s.run(*at_start);
  REQUIRE(s.out.outbox.size() == 1);  // not again
  s.out.terminate = true;
  s.run(*at_end);
  s.run(*at_end);
  REQUIRE(s.out.outbox.size() == 2);
  at_start->reset();
  s.out.outbox.clear();
  s.run(*at_start);
  REQUIRE(s.out.outbox.size() == 1);  // a new maneuver sends again
}

TEST_CASE("force_terminate and force_next reach the other sphere's housekeeping (B.3.6)", "[sci][flow][radio]") {
  Builtins b;
  // Sphere 2 flies a three-maneuver test; sphere 1 drives it.
  FakeSphere one, two;
  one.id = 1;
  two.id = 2;
  one.test_time = 20.0;
  auto force = b.make_when("force_terminate", "start", {{"sphere", {2}}, {"maneuver", {3}}, {"delay", {0.5}}});
  force->reset();
  one.run(*force);
  deliver(one, {&two});
  REQUIRE(two.shared.forced.valid);
  REQUIRE(two.shared.forced.terminate_now);
  REQUIRE(two.shared.forced.maneuver == 3);
  REQUIRE(two.shared.forced.at_test_time == Approx(20.5));

  // The runner's B.3.6 helpers on a plan with three maneuvers.
  test::TempFile table("force.yaml",
                       "format: spheres/1\nname: f\nspheres:\n  - id: 2\n    tests:\n      - test: 1\n        maneuvers:\n"
                       "          - {name: a, sequence: [terminate_nreps: {count: 1}]}\n"
                       "          - {name: b, sequence: [terminate_nreps: {count: 1}]}\n"
                       "          - {name: c, sequence: [terminate_nreps: {count: 1}]}\n");
  sci::PluginLoader loader;
  const sci::Plan plan = sci::load_table(table.path(), b.registry, loader);
  sci::ManeuverRunner runner(plan, 2);
  runner.start(1, 1);
  REQUIRE(runner.forced_switch(two.shared, 20.4) == 0);
  REQUIRE(runner.forced_switch(two.shared, 20.5) == 3);

  // force_next: taken when the current maneuver ends, and it beats goto/nextManeuver.
  FakeSphere one_b;
  one_b.id = 1;
  auto next = b.make_when("force_next", "start", {{"sphere", {2}}, {"maneuver", {1}}});
  next->reset();
  one_b.run(*next);
  FakeSphere two_b;
  two_b.id = 2;
  deliver(one_b, {&two_b});
  REQUIRE(two_b.shared.forced.valid);
  REQUIRE_FALSE(two_b.shared.forced.terminate_now);
  REQUIRE(runner.forced_switch(two_b.shared, 100.0) == 0);  // not immediate
  sci::ControlOutputs ended;
  ended.terminate = true;
  ended.next_maneuver = 2;
  REQUIRE(runner.next_after(ended, two_b.shared) == 1);      // forced takes preference
  REQUIRE(runner.next_after(ended, sci::SphereShared{}) == 2);  // else nextManeuver
  ended.next_maneuver = sci::kNextManeuver;
  REQUIRE(runner.next_after(ended, sci::SphereShared{}) == 2);  // else increment
  runner.start(1, 3);
  REQUIRE(runner.next_after(ended, sci::SphereShared{}) == sci::kTestDone);  // past the last one
}

TEST_CASE("wait_for_all terminates two spheres together after both are ready (fake radio)", "[sci][flow][radio]") {
  Builtins b;
  // Each sphere: terminate_nreps(n) as its own condition, then wait_for_all(delay 1.0 s).
  auto seq = [&](int n) {
    return b.maneuver({{"terminate_nreps", {{"count", {static_cast<double>(n)}}}}, {"wait_for_all", {{"delay", {1.0}}}}});
  };
  sci::Maneuver m1 = seq(5), m2 = seq(23);  // sphere 1 (PADS master) is ready at step 5, sphere 2 at 23
  FakeSphere s1, s2;
  s1.id = 1;
  s2.id = 2;
  s1.pads_master = s2.pads_master = 1;
  for (FakeSphere* s : {&s1, &s2}) s->shared.participants = 0b110;
  m1.reset();
  m2.reset();
  int end1 = -1, end2 = -1;
  for (int k = 0; k < 100 && (end1 < 0 || end2 < 0); ++k) {
    if (end1 < 0) s1.run(m1);
    if (end2 < 0) s2.run(m2);
    if (end1 < 0 && s1.out.terminate) end1 = k;
    if (end2 < 0 && s2.out.terminate) end2 = k;
    deliver(s1, {&s2});
    deliver(s2, {&s1});
    s1.advance();
    s2.advance();
  }
  // Sphere 2 is ready at step 22 (t = 2.2 s); the master hears it before its next step
  // (t = 2.3 s), commands termination at 2.3 + 1.0 s and ends 1.0 s after, as does sphere 2.
  REQUIRE(end1 == 33);
  REQUIRE(end2 == 33);
}

TEST_CASE("wait_for_all alone on one sphere behaves as delay_termination", "[sci][flow]") {
  Builtins b;
  auto m = b.maneuver({{"terminate_elapsed", {{"time", {0.3}}}}, {"wait_for_all", {{"delay", {0.2}}}}});
  FakeSphere s;
  s.shared.participants = 0b10;
  m.reset();
  int end = -1;
  for (int k = 0; k < 20 && end < 0; ++k) {
    s.run(m);
    if (s.out.terminate) end = k;
    deliver(s, {});
    s.advance();
  }
  REQUIRE(end == 5);  // ready at 0.3 s, terminates 0.2 s later
}
