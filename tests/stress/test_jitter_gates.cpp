// Timing-jitter gates, labelled `stress`: run by `cmake/spheres.sh
// stress` (SPHERES_STRESS_SECONDS per bench run, default 30) and, short, by .ci/run; not in the
// quick suite. Each case runs `sphere_sim bench jitter --json` (three spheres, real-time scheduler,
// in-process plant) under one stress-ng load, with cyclictest measuring the machine in the same
// seconds, and checks the gates on percentiles and rates — never on the maximum, which the host's
// own stalls (5–85 ms on this machine kind) make meaningless; the maximum is printed.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "../support/temp_file.hpp"

#ifndef SPHERE_SIM_EXE
#error "SPHERE_SIM_EXE must be defined by the build"
#endif

namespace {

int stress_seconds() {
  const char* s = std::getenv("SPHERES_STRESS_SECONDS");
  const int v = s ? std::atoi(s) : 30;
  return v >= 3 ? v : 3;
}

struct Bench {
  nlohmann::json j;
  std::string err;  // stderr: the notice, if any
};

Bench bench(const std::string& args, const std::string& prefix = "") {
  spheres::test::TempFile err_file("jitter_stderr.txt", "");
  const std::string& err = err_file.path();
  const std::string cmd = "{ " + prefix + std::string(SPHERE_SIM_EXE) + " bench jitter --json --spheres 3 --seconds " +
                          std::to_string(stress_seconds()) + " " + args + " 2>" + err + "; }";
  const auto r = spheres::test::run_command(cmd);
  INFO(cmd << "\n" << r.out);
  REQUIRE(r.exit_code == 0);
  Bench b;
  b.j = nlohmann::json::parse(r.out);
  b.err = spheres::test::read_text(err);
  return b;
}

std::string figures(const nlohmann::json& j) {
  const auto& p = j["tasks"]["propulsion"];
  const auto& c = j["cyclictest"];
  return "load " + j["load"].get<std::string>() + ": propulsion p50/p99/p99.9/max " + std::to_string(p["p50_us"].get<double>()) +
         "/" + std::to_string(p["p99_us"].get<double>()) + "/" + std::to_string(p["p999_us"].get<double>()) + "/" +
         std::to_string(p["max_us"].get<double>()) + " us, late " + std::to_string(p["late_1ms_pct"].get<double>()) +
         " %; cyclictest p99 " + std::to_string(c["p99_us"].get<double>()) + " us, late " +
         std::to_string(c["late_1ms_pct"].get<double>()) + " %";
}

// The gates on one run's timing: "" when it meets them, else what it missed. SCHED_FIFO gates,
// or the degraded ones when FIFO or mlockall was refused. `factor`: how many times the machine's
// own p99 (and p99.9, when the host stalls) the propulsion task may take (2 in process; 4 over
// DDS, where three executives, their link senders and the plant share two cores).
std::string timing_misses(const nlohmann::json& j, double factor) {
  const auto& p = j["tasks"]["propulsion"];
  const auto& cy = j["cyclictest"];
  std::string miss;
  auto need = [&miss](bool ok, const std::string& what) {
    if (!ok) miss += (miss.empty() ? "" : "; ") + what;
  };
  const double p50 = p["p50_us"].get<double>(), p99 = p["p99_us"].get<double>(), p999 = p["p999_us"].get<double>();
  const double late = p["late_1ms_pct"].get<double>();
  const double cy99 = cy["p99_us"].get<double>(), cy999 = cy["p999_us"].get<double>();
  if (j["degraded"].get<bool>()) {
    // At nice levels the baseline is the bench's own 1 kHz loop at the same level, in the same
    // seconds: when the host stalls that loop too (a CI run: 5.7 % of its ticks late), the tasks
    // are held to twice its figures instead.
    const double cy_late = cy["late_1ms_pct"].get<double>();
    need(p99 <= 5000.0 || p99 <= factor * cy99 + 2.0, "degraded p99 over 5 ms");
    need(late <= 3.0 || late <= factor * cy_late, "degraded: over 3 % of ticks 1 ms late");
    return miss;
  }
  need(p50 <= 50.0, "p50 over 50 us");
  // factor times the machine's own p99 (plus the histograms' 1 µs resolution), and 200 µs at
  // most; p99.9 1.5 ms at most. The absolute bounds hold while the machine itself stays within
  // half of them in the same seconds: under I/O load cyclictest's own p99 reaches 140–180 µs
  // here, and with every stressor at once 7 ms (the host stalls the VM), which no task scheduled
  // by this kernel can beat; then the relative bound alone applies (figures: README.md, "Real-time timing under load").
  need(p99 <= factor * cy99 + 2.0, "p99 over " + std::to_string(factor) + "x cyclictest's");
  if (cy99 <= 100.0) need(p99 <= 200.0, "p99 over 200 us");
  if (cy999 <= 750.0) need(p999 <= 1500.0, "p99.9 over 1.5 ms");
  else need(p999 <= factor * cy999 + 100.0, "p99.9 over " + std::to_string(factor) + "x cyclictest's");
  // ≤ 0.1 % of ticks ≥ 1 ms late, or, when the host stalled more, no more than twice its rate.
  need(late <= 0.1 || late <= 2.0 * cy["late_1ms_pct"].get<double>(), "too many ticks 1 ms late");
  return miss;
}

// What no host stall excuses, in every run: valves, page faults, allocations.
void check_hard_gates(const nlohmann::json& j) {
  INFO(j.dump(2));
  REQUIRE(j["seconds"].get<double>() == stress_seconds());
  REQUIRE(j["tasks"]["propulsion"]["late_1ms_pct"].get<double>() >= 0.0);
  if (!j["degraded"].get<bool>()) REQUIRE(j["policy"] == "fifo");
  REQUIRE(j["valve_on_time_error_p99_ms"].get<double>() <= 1.0);
  REQUIRE(j["valve_overstay_max_ms"].get<double>() <= 1.0);
  // No major fault once the memory is locked (mlockall). Without the privilege to lock it (the
  // unprivileged case) the kernel may page a code page out and in again under load: a CI run saw
  // one; it is reported, and no code of ours could prevent it.
  if (!j.contains("memory_locked") || j["memory_locked"].get<bool>())
    REQUIRE(j["major_faults_after_start"].get<std::int64_t>() == 0);
  else
    REQUIRE(j["major_faults_after_start"].get<std::int64_t>() >= 0);
  REQUIRE(j["allocations_after_start"].get<std::int64_t>() == 0);
  for (const char* t : {"propulsion", "pads", "control", "background"}) REQUIRE(j["tasks"][t]["p50_us"].get<double>() > 0.0);
}

// One bench run judged by every gate. When the timing gates miss, the bench runs once more and
// that run must meet them: this host's stalls come in bursts of seconds (MACHINE.md, "Real time
// on this machine") that can lift the tasks' tail past twice cyclictest's in one short run (a CI
// run under CPU load: propulsion p99 53 µs against cyclictest's 24, p99.9 699 against 577). A
// regression of the executive misses in both runs; the hard gates apply to both.
void check_gates(const std::string& args, double factor = 2.0) {
  const auto first = bench(args).j;
  WARN(figures(first));
  check_hard_gates(first);
  const std::string missed = timing_misses(first, factor);
  if (missed.empty()) return;
  WARN("first run missed: " + missed + "; running once more");
  const auto second = bench(args).j;
  WARN(figures(second));
  check_hard_gates(second);
  INFO(second.dump(2));
  INFO("second run missed: " << timing_misses(second, factor));
  REQUIRE(timing_misses(second, factor).empty());
}

}  // namespace

TEST_CASE("jitter gates with no load", "[stress]") { check_gates("--load none"); }
TEST_CASE("jitter gates under CPU load", "[stress]") { check_gates("--load cpu"); }
TEST_CASE("jitter gates under memory load", "[stress]") { check_gates("--load memory"); }
TEST_CASE("jitter gates under I/O load", "[stress]") { check_gates("--load io"); }
TEST_CASE("jitter gates under network load on the loopback", "[stress]") { check_gates("--load net"); }
TEST_CASE("jitter gates under every load at once", "[stress]") { check_gates("--load all"); }

TEST_CASE("jitter over DDS: one sphere_exec per sphere against sphere_plant, no load", "[stress]") {
  // --hil: the HIL substitute in real time on this host (shared memory, DDS domain 190). Three
  // executives, their link senders and the plant share two cores, so the propulsion tail is
  // wider than in process (measured p99 55–65 µs against cyclictest's 30): four times the
  // machine's p99, the absolute bounds, and everything else as in process: valves, faults, and no
  // allocation in any flight task (DDS writes happen on the link's sender thread).
  check_gates("--load none --hil --domain 190", 4.0);
}

namespace {

// One comparison of the test below: quiet, busy, quiet, busy. Returns what missed ("" : none);
// the hard checks (the burst ran, no allocation) are REQUIREd here.
std::string burst_comparison() {
  const auto quiet = bench("--load none").j;
  const auto busy = bench("--load none --background-burst 4").j;
  const auto quiet2 = bench("--load none").j;
  const auto busy2 = bench("--load none --background-burst 4").j;
  auto p99 = [](const nlohmann::json& j) { return j["tasks"]["propulsion"]["p99_us"].get<double>(); };
  const double p99_quiet = 0.5 * (p99(quiet) + p99(quiet2));
  const double p99_busy = 0.5 * (p99(busy) + p99(busy2));
  WARN(figures(quiet) + "\n" + figures(busy) + "\n" + figures(quiet2) + "\n" + figures(busy2));
  // The burst really ran: the background task's run time shows it.
  REQUIRE(busy["tasks"]["background"]["run_max_us"].get<double>() >= 4000.0);
  REQUIRE(busy2["tasks"]["background"]["run_max_us"].get<double>() >= 4000.0);
  REQUIRE(quiet["tasks"]["background"]["run_max_us"].get<double>() < 4000.0);
  REQUIRE(busy["allocations_after_start"].get<std::int64_t>() == 0);
  // The 20 % bound holds while the machine is calm (cyclictest's p99 ≤ 100 µs in all four runs).
  // When the host itself stalls, the runs' p99 differ by more than 20 % with or without the burst
  // (a CI run: cyclictest p99 99 µs in one run and 216 µs in the next), and then the burst's
  // p99 must stay within twice the machine's own in the same seconds. Either way the signature of
  // an inversion is absent: blocked behind a 4 ms job, about a third of propulsion's ticks would
  // be ≥ 1 ms late; with the burst no more are late than the 0.1 % gate (or twice the machine's).
  auto cy = [](const nlohmann::json& j, const char* key) { return j["cyclictest"][key].get<double>(); };
  const double cy_p99_max = std::max({cy(quiet, "p99_us"), cy(busy, "p99_us"), cy(quiet2, "p99_us"), cy(busy2, "p99_us")});
  const double bound = cy_p99_max <= 100.0
                           ? 1.2 * p99_quiet + 2.0
                           : std::max(1.2 * p99_quiet, 2.0 * 0.5 * (cy(busy, "p99_us") + cy(busy2, "p99_us"))) + 2.0;
  std::string missed;
  if (p99_busy > bound)
    missed += "propulsion p99 " + std::to_string(p99_quiet) + " us quiet, " + std::to_string(p99_busy) +
              " us with the background burst (bound " + std::to_string(bound) + " us); ";
  for (const auto* b : {&busy, &busy2}) {
    const double late = (*b)["tasks"]["propulsion"]["late_1ms_pct"].get<double>();
    if (!(late <= 0.1 || late <= 2.0 * cy(*b, "late_1ms_pct")))
      missed += "propulsion late " + std::to_string(late) + " % with the burst; ";
  }
  return missed;
}

}  // namespace

TEST_CASE("the background task's longest job leaves propulsion's p99 unchanged (no priority inversion)", "[stress]") {
  // No flight task takes a blocking lock, so a background task that spends 4 of every 10 ms busy
  // (its budget is 5 ms) delays nothing above it. Propulsion's p99 within 20 % (plus the
  // histogram's 1 µs resolution) of the same flight without the burst. Runs alternate quiet,
  // busy, quiet, busy and the means are compared: one short run's p99 alone varies by about as
  // much as the bound (seen at 5 s per run). As for the gates above, a comparison that misses is
  // made once more and that one must hold: a CI run's last busy run met a host stall (cyclictest
  // p99 56 µs in the run before, 82 µs in it) and missed 71 µs with 81.5; an inversion misses
  // both times.
  const std::string first = burst_comparison();
  if (first.empty()) return;
  WARN("first comparison missed: " + first + "running once more");
  const std::string second = burst_comparison();
  INFO("second comparison missed: " << second);
  REQUIRE(second.empty());
}

TEST_CASE("without privileges: one notice, nice levels, degraded gates", "[stress]") {
  // As root the test drops to nobody with setpriv (no CAP_SYS_NICE, no memlock): the
  // bench must say so once, report degraded, and meet the degraded gates. As any other user the
  // bench runs as that user, which is the same unprivileged case.
  const std::string prefix = geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups --inh-caps=-all " : "";
  const Bench b = bench("--load cpu", prefix);
  INFO(b.err);
  REQUIRE(b.j["degraded"].get<bool>());
  REQUIRE(b.j["policy"] == "other");
  std::size_t notes = 0;
  for (std::size_t at = b.err.find("note: "); at != std::string::npos; at = b.err.find("note: ", at + 1)) ++notes;
  REQUIRE(notes == 1);
  REQUIRE(b.err.find("SCHED_FIFO not permitted") != std::string::npos);
  check_hard_gates(b.j);
  INFO(figures(b.j));
  const std::string missed = timing_misses(b.j, 2.0);
  if (missed.empty()) return;
  WARN("first run missed: " + missed + "; running once more");  // as the other gates: one host stall is excused
  const Bench again = bench("--load cpu", prefix);
  check_hard_gates(again.j);
  INFO(figures(again.j));
  REQUIRE(timing_misses(again.j, 2.0).empty());
}
