// Propulsion task (4.1, B.2.4): on-time countdown, thrustersUsed, tankTime, and late ticks.
#include <stdexcept>

#include <catch2/catch.hpp>

#include "spheres/executive/propulsion.hpp"

using spheres::exec::Propulsion;

namespace {
std::array<int, 12> times(std::initializer_list<std::pair<int, int>> id_ms) {
  std::array<int, 12> a{};
  for (auto [id, ms] : id_ms) a[static_cast<std::size_t>(id - 1)] = ms;
  return a;
}
}  // namespace

TEST_CASE("on-times count down at 1 kHz: a valve is open exactly its on-time", "[executive][propulsion]") {
  Propulsion p;
  // The 4.3.7 example: thrusters 1, 4, 12 for 50 ms, 7 for 100 ms, 8 and 9 for 35 ms.
  p.command(times({{1, 50}, {4, 50}, {12, 50}, {7, 100}, {8, 35}, {9, 35}}), 1000);
  std::array<int, 12> open_ms{};
  for (spheres::hal::Millis t = 990; t < 1200; ++t) {
    const auto mask = p.tick(t);
    for (int j = 0; j < 12; ++j)
      if ((mask >> j) & 1U) ++open_ms[static_cast<std::size_t>(j)];
    if (t < 1000) REQUIRE(mask == 0);  // nothing before the command's period starts
  }
  REQUIRE(open_ms == times({{1, 50}, {4, 50}, {12, 50}, {7, 100}, {8, 35}, {9, 35}}));
  REQUIRE(p.tank_time_ms() == 3 * 50 + 100 + 2 * 35);
  REQUIRE(p.take_used() == times({{1, 50}, {4, 50}, {12, 50}, {7, 100}, {8, 35}, {9, 35}}));
  REQUIRE(p.take_used() == std::array<int, 12>{});  // cleared by the reader
  REQUIRE(p.stats().late_ticks == 0);
}

TEST_CASE("a new command replaces what remains of the previous one", "[executive][propulsion]") {
  Propulsion p;
  p.command(times({{3, 80}}), 0);
  for (int t = 0; t < 50; ++t) p.tick(t);
  p.command(times({{3, 10}, {10, 10}}), 50);
  int open3 = 0, open10 = 0;
  for (int t = 50; t < 200; ++t) {
    const auto m = p.tick(t);
    open3 += (m >> 2) & 1U;
    open10 += (m >> 9) & 1U;
  }
  REQUIRE(open3 == 10);
  REQUIRE(open10 == 10);
}

TEST_CASE("a late tick closes expired valves at once and records the overshoot", "[executive][propulsion]") {
  Propulsion p;
  p.command(times({{1, 30}, {2, 100}}), 0);
  for (int t = 0; t <= 20; ++t) p.tick(t);   // 20 ms charged: 10 and 80 remain
  // The thread stalls for 25 ms: the next tick is at t = 45.
  const auto mask = p.tick(45);
  REQUIRE((mask & 0b01) == 0);               // thruster 1 expired during the stall: closed now
  REQUIRE((mask & 0b10) == 0b10);            // thruster 2 still has 55 ms
  REQUIRE(p.remaining()[1] == 55);
  REQUIRE(p.stats().late_ticks == 1);
  REQUIRE(p.stats().max_gap_ms == 25);
  REQUIRE(p.stats().overshoot_ms == 15);     // the tick came 25 ms after with 10 ms left
  REQUIRE(p.stats().max_overshoot_ms == 15);
  // The valve driver's timer closed thruster 1 at its on-time: it is charged 30 ms, not 45.
  const auto used = p.take_used();
  REQUIRE(used[0] == 30);
  REQUIRE(used[1] == 45);
  // A command that reaches the propulsion task late starts late but keeps its whole on-time
  // (the interrupt counts on-times from the tick that takes them, B.2.4); the delay is counted.
  p.command(times({{5, 40}}), 50);
  p.tick(60);
  REQUIRE(p.remaining()[4] == 40);
  REQUIRE(p.stats().late_starts == 1);
  REQUIRE(p.stats().max_start_delay_ms == 10);
}

TEST_CASE("a command handed over in ms t opens its valves at t+1 for exactly its on-time", "[executive][propulsion]") {
  // The lockstep order within one millisecond: propulsion tick t, then the control job of t,
  // whose command starts at t + 1 (propulsion.hpp). Every pulse length is delivered whole.
  for (const int u : {10, 15, 20, 50, 100, 300}) {
    Propulsion p;
    int open = 0;
    spheres::hal::Millis first_open = -1;
    for (spheres::hal::Millis t = 0; t < 1000; ++t) {
      const auto mask = p.tick(t);
      if (mask & 1U) {
        ++open;
        if (first_open < 0) first_open = t;
      }
      if (t == 100) p.command(times({{1, u}}), t + 1);  // the control job of ms 100
    }
    REQUIRE(first_open == 101);
    REQUIRE(open == u);
    REQUIRE(p.stats().late_starts == 0);
  }
}

TEST_CASE("a valve commanded again as its on-time ends stays open (held open, Eq. 2.3 with τ = 0)",
          "[executive][propulsion]") {
  Propulsion p;
  int closed_ticks_after_open = 0;
  bool opened = false;
  for (spheres::hal::Millis t = 0; t < 2000; ++t) {
    const auto mask = p.tick(t);
    if (mask & 1U) opened = true;
    else if (opened && t < 1001) ++closed_ticks_after_open;
    if (t % 100 == 0 && t < 1000) p.command(times({{1, 100}}), t + 1);  // saturated: the whole period
  }
  REQUIRE(closed_ticks_after_open == 0);
  REQUIRE(p.tank_time_ms() == 1000);
}

TEST_CASE("disabled thrusters close within one tick and ignore commands", "[executive][propulsion]") {
  Propulsion p;
  p.command(times({{6, 500}}), 0);
  p.tick(0);
  REQUIRE(p.mask() == 0b100000);
  p.set_enabled(false);
  REQUIRE(p.tick(1) == 0);
  p.command(times({{6, 500}}), 2);
  REQUIRE(p.tick(2) == 0);
  p.set_enabled(true);
  p.command(times({{6, 5}}), 3);
  REQUIRE(p.tick(3) == 0b100000);
}

TEST_CASE("idle ticks counted in one go (quiet spans) leave the same counters as ticked one by one",
          "[executive][propulsion][quiet_spans]") {
  Propulsion ticked, counted;
  CHECK_FALSE(ticked.idle());  // not started: its first tick sends the closed valves
  for (Propulsion* p : {&ticked, &counted}) {
    p->command(times({{2, 12}}), 5);
    for (spheres::hal::Millis t = 1; t <= 20; ++t) p->tick(t);  // the pulse: 5..16
    REQUIRE(p->idle());
    REQUIRE(p->mask() == 0);
  }
  for (spheres::hal::Millis t = 21; t <= 57; ++t) ticked.tick(t);
  counted.count_idle_ticks(37, 57);
  // Then a late tick (a gap of 3 ms) and a new pulse, on both.
  for (Propulsion* p : {&ticked, &counted}) {
    p->tick(60);
    p->command(times({{7, 4}}), 61);
    for (spheres::hal::Millis t = 61; t <= 70; ++t) p->tick(t);
  }
  const auto &a = ticked.stats(), &b = counted.stats();
  CHECK(a.ticks == 20 + 37 + 1 + 10);
  CHECK(b.ticks == a.ticks);
  CHECK(b.late_ticks == a.late_ticks);
  CHECK(a.late_ticks == 1);
  CHECK(b.max_gap_ms == a.max_gap_ms);
  CHECK(a.max_gap_ms == 3);
  CHECK(b.overshoot_ms == a.overshoot_ms);
  CHECK(counted.tank_time_ms() == ticked.tank_time_ms());
  CHECK(ticked.tank_time_ms() == 12 + 4);
  // A count that starts after a gap is a late tick too, as the first of those ticks would be.
  Propulsion gap;
  gap.tick(1);
  gap.count_idle_ticks(5, 10);  // ticks 6..10: 5 ms after the last
  CHECK(gap.stats().late_ticks == 1);
  CHECK(gap.stats().max_gap_ms == 5);
  CHECK(gap.stats().ticks == 6);
}

TEST_CASE("steady ticks counted in one go (busy spans) leave the same state as ticked one by one",
          "[executive][propulsion][busy_spans]") {
  // A pulse set: thruster 2 for 30 ms, 5 for 12 ms, 9 for 45 ms, from tick 4.
  auto start = [](Propulsion& p) {
    p.command(times({{2, 30}, {5, 12}, {9, 45}}), 4);
    for (spheres::hal::Millis t = 1; t <= 4; ++t) p.tick(t);
  };
  Propulsion ticked, counted;
  start(ticked);
  start(counted);
  CHECK(Propulsion().steady_ticks(0) == 0);  // not started
  CHECK(counted.steady_ticks(3) == 0);       // not the last tick's time
  // Tick 4 opened the valves (30, 12 and 45 ms left; a tick charges the previous tick's open
  // valves). The first to close, thruster 5, changes the mask at the tick that charges its last
  // ms, 4 + 12 = 16: steady are ticks 5..15, eleven of them.
  REQUIRE(counted.steady_ticks(4) == 11);
  CHECK_THROWS_AS(counted.count_steady_ticks(12, 16), std::logic_error);
  counted.count_steady_ticks(11, 15);
  for (spheres::hal::Millis t = 5; t <= 15; ++t) CHECK(ticked.tick(t) == 0b100010010);
  CHECK(counted.mask() == ticked.mask());
  CHECK(counted.remaining() == ticked.remaining());
  CHECK(counted.remaining()[4] == 1);
  CHECK(counted.tank_time_ms() == ticked.tank_time_ms());
  CHECK(ticked.tank_time_ms() == 3 * 11);  // ticks 5..15 charged each of the three
  CHECK(counted.take_used() == ticked.take_used());
  CHECK(counted.stats().ticks == ticked.stats().ticks);
  CHECK(counted.stats().late_ticks == ticked.stats().late_ticks);
  CHECK(counted.stats().max_gap_ms == ticked.stats().max_gap_ms);
  // The bound is tight: the next tick closes thruster 5.
  CHECK(counted.steady_ticks(15) == 0);
  CHECK(counted.tick(16) == 0b100000010);
  CHECK(ticked.tick(16) == counted.mask());
  // Thruster 2 has 18 ms left after tick 16 (30 from tick 4): steady for 17 more ticks.
  CHECK(counted.steady_ticks(16) == 17);
  // Nothing is steady with a command waiting, disabled, or with every valve closed.
  counted.command(times({{1, 5}}), 18);
  CHECK(counted.steady_ticks(16) == 0);
  Propulsion off;
  start(off);
  off.set_enabled(false);
  CHECK(off.steady_ticks(4) == 0);
  Propulsion closed;
  closed.tick(1);
  CHECK(closed.steady_ticks(1) == 0);
}
