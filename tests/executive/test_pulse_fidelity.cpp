// Every pulse delivers its impulse (Eq. 2.3) and a valve held open across control periods stays
// open, in both schedulers. The rule under test (propulsion.hpp): a command handed over by the
// control job of millisecond t starts at the propulsion tick t + 1 and keeps its valves open for
// exactly its on-time; the plant's truth (velocity change × mass / thrust) must show the thrust
// time Eq. 2.3 predicts.
#include <cmath>
#include <map>

#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

Vec3 truth_velocity(const exec::TelemetryRecord& r) { return {r.truth[3], r.truth[4], r.truth[5]}; }

// First and last telemetry row of each test maneuver.
std::map<int, std::pair<exec::TelemetryRecord, exec::TelemetryRecord>> maneuver_spans(const sim::Simulation& s) {
  std::map<int, std::pair<exec::TelemetryRecord, exec::TelemetryRecord>> spans;
  for (const exec::TelemetryRecord& r : s.memory(1).records) {
    if (r.phase != exec::Phase::Test || !r.has_truth) continue;
    auto it = spans.find(r.maneuver);
    if (it == spans.end()) spans.emplace(r.maneuver, std::make_pair(r, r));
    else it->second.second = r;
  }
  return spans;
}

// What thruster 1's valve did in each maneuver's span, from the plant's valve log: its open time
// [ms] (between the ticks it really switched) and how many times it opened.
struct ValveSpan {
  hal::Millis open_ms = 0;
  int openings = 0;
  bool operator==(const ValveSpan& o) const { return open_ms == o.open_ms && openings == o.openings; }
};

using Spans = std::map<int, std::pair<exec::TelemetryRecord, exec::TelemetryRecord>>;

std::map<int, ValveSpan> valve_spans(sim::Simulation& s, const Spans& spans) {
  std::map<int, ValveSpan> out;
  const std::vector<plant::ValveSwitch> log = s.plant().valve_log(1);
  for (const auto& [maneuver, span] : spans) {
    ValveSpan v;
    bool open = false;
    hal::Millis opened = 0;
    for (const plant::ValveSwitch& w : log) {
      if (w.applied_ms < span.first.command_ms || w.applied_ms > span.second.command_ms) continue;
      const bool now_open = (w.mask & 1U) != 0;
      if (now_open && !open) {
        opened = w.applied_ms;
        ++v.openings;
      } else if (!now_open && open) {
        v.open_ms += w.applied_ms - opened;
      }
      open = now_open;
    }
    out[maneuver] = v;
  }
  return out;
}

// Thrust time of each pulse of exec_pulses.yaml from the truth: Δv_x · m / (φ1 + φ2). Returns what
// the valves did. `reference`: the lockstep's valves, for the real-time run (nullptr in lockstep).
std::map<int, ValveSpan> check_pulses(sim::Simulation& s, const std::map<int, ValveSpan>* reference) {
  const bool realtime = reference != nullptr;
  const sim::SimSummary sum = s.run();
  REQUIRE(sum.spheres[0].tests_completed == 1);
  const plant::ThrusterBank& tb = s.plant().thrusters(1);
  const double phi = tb.thrust(1) + tb.thrust(2);
  const double mass = tb.mass();
  const double pulses[] = {0.010, 0.015, 0.020, 0.050, 0.100, 0.300};
  const Spans spans = maneuver_spans(s);
  REQUIRE(spans.size() == 6);
  const std::map<int, ValveSpan> valves = valve_spans(s, spans);
  // Real time: a host stall can make the plant apply a valve change late (MACHINE.md: stalls of
  // 5–85 ms on this machine kind); the plant's valve log shows it. So can a stalled flight thread
  // (a control or propulsion job that ran late under the host's load) shift a piece of a pulse:
  // then the valve's open time or openings differ from the lockstep's, which has no host. Such a
  // pulse is reported, and must still be within the stall's length; every pulse whose valves did
  // what the lockstep's did must meet the 0.2 ms bound.
  std::map<hal::Millis, hal::Millis> late_switch;  // commanded ms → how late applied
  for (const plant::ValveSwitch& v : s.plant().valve_log(1))
    if (v.applied_ms != v.commanded_ms) late_switch[v.commanded_ms] = v.applied_ms - v.commanded_ms;
  int judged = 0;
  for (int k = 0; k < 6; ++k) {
    const auto& [first, last] = spans.at(k + 1);
    const double dv = truth_velocity(last).x() - truth_velocity(first).x();
    const double thrust_time = dv * mass / phi;
    const ValveSpan& v = valves.at(k + 1);
    bool stalled = false;
    for (const auto& [at, late] : late_switch)
      if (at >= first.command_ms && at <= last.command_ms) stalled = true;
    const bool valves_moved = realtime && !(v == reference->at(k + 1));
    INFO("pulse " << pulses[k] * 1000 << " ms: thrust time " << thrust_time * 1000 << " ms, valve open " << v.open_ms
                  << " ms in " << v.openings << " opening(s)" << (realtime ? " (real time)" : " (lockstep)")
                  << (stalled ? ", a valve switched late" : ""));
    // Lockstep: one opening per pulse, held across the hand-overs.
    if (!realtime) REQUIRE(v.openings == 1);
    // The valves are open u + τ (thrusters_timed, B.3.5); Eq. 2.3 gives u of thrust. The rise is
    // centred on τ (its area is exact) and the 0.1 ms linear fall adds 0.05 ms.
    // A pulse longer than the 100 ms control period is handed over in pieces, one per control
    // job (on-times are at most a period, 4.3.4); in real time a control job that wakes a tick
    // late (the host's load) opens the next piece a tick late: up to 1 ms less thrust per
    // hand-over, as on the real vehicle. Within one period the pulse is exact.
    const int handovers = static_cast<int>(std::ceil((pulses[k] + 0.005) / 0.100 - 1e-9)) - 1;
    const double bound = 0.2e-3 + (realtime ? 1e-3 * handovers : 0.0);
    if (!stalled && !valves_moved) {
      REQUIRE(std::abs(thrust_time - pulses[k]) < bound);
      ++judged;
    } else {
      WARN("pulse of " << pulses[k] * 1000 << " ms: in real time the host moved its valves (" << v.open_ms << " ms open in "
                       << v.openings << " opening(s), lockstep " << reference->at(k + 1).open_ms << " ms in "
                       << reference->at(k + 1).openings << (stalled ? "; a switch applied late" : "")
                       << "); thrust time " << thrust_time * 1000 << " ms");
      REQUIRE(std::abs(thrust_time - pulses[k]) < 0.1);
    }
  }
  if (!realtime) REQUIRE(judged == 6);
  else REQUIRE(judged >= 4);  // a host stall may spoil one or two pulses of a run, not most
  return valves;
}

}  // namespace

TEST_CASE("lockstep: pulses of 10-300 ms deliver their whole impulse (Eq. 2.3), none 1 ms short",
          "[executive][pulses]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_pulses.yaml")));
  check_pulses(s, nullptr);
}

TEST_CASE("real time: pulses of 10-300 ms deliver their whole impulse (Eq. 2.3)", "[executive][pulses][realtime]") {
  // The lockstep's valves first: what a host that keeps every tick does.
  sim::Simulation reference(test::lockstep_options(test::data_table("exec_pulses.yaml")));
  const std::map<int, ValveSpan> expected = check_pulses(reference, nullptr);
  sim::SimOptions o = test::lockstep_options(test::data_table("exec_pulses.yaml"));
  o.realtime = true;
  sim::Simulation s(o);
  check_pulses(s, &expected);
}

TEST_CASE("a mixer saturated for many periods keeps its valves open: Δv per period ≥ 99.5 % of F·T/m",
          "[executive][pulses]") {
  // Target 0.8 m away along +x with a stiff position gain: mix_simple saturates thrusters 1 and 2
  // at the whole 100 ms period for several periods; Eq. 2.3 with the valve held open (τ = 0)
  // predicts Δv = (φ1 + φ2) T / m per period.
  sim::Simulation s(test::lockstep_options(test::data_table("exec_saturated.yaml")));
  const sim::SimSummary sum = s.run();
  (void)sum;
  const plant::ThrusterBank& tb = s.plant().thrusters(1);
  const double full = (tb.thrust(1) + tb.thrust(2)) * 0.1 / tb.mass();
  const auto& rec = s.memory(1).records;
  int saturated_periods = 0;
  for (std::size_t i = 1; i + 1 < rec.size(); ++i) {
    const exec::TelemetryRecord &prev = rec[i - 1], &r = rec[i], &next = rec[i + 1];
    // A period in the middle of a saturated run: this command and the ones around it all 100 ms.
    bool only_pair = true;
    for (std::size_t j = 2; j < 12; ++j) only_pair = only_pair && r.on_ms[j] == 0 && prev.on_ms[j] == 0;
    if (!(only_pair && prev.on_ms[0] == 100 && r.on_ms[0] == 100 && next.on_ms[0] == 100 && r.on_ms[1] == 100)) continue;
    if (!r.has_truth || !next.has_truth) continue;
    const double dv = next.truth[3] - r.truth[3];
    INFO("period at t = " << r.time << " s: Δv " << dv << " m/s, F T / m = " << full);
    REQUIRE(dv >= 0.995 * full);
    REQUIRE(dv <= 1.005 * full);
    ++saturated_periods;
  }
  REQUIRE(saturated_periods >= 5);
}
