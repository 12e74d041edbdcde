// The lockstep's profile (sphere_sim bench speed): it accounts for the loop's time part by part
// and changes nothing of the flight.
#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/executive/cpu_profile.hpp"

using namespace spheres;

TEST_CASE("a profiled lockstep run flies the same bytes and puts every part's time in its place",
          "[executive][lockstep][profile]") {
  auto fly = [](exec::CpuProfile* profile) {
    auto o = test::lockstep_options(test::config_table("example2_formation.yaml"));
    o.profile = profile;
    o.duration_limit = 30.0;
    sim::Simulation s(o);
    const sim::SimSummary sum = s.run();
    REQUIRE(sum.error.empty());
    return std::make_tuple(s.memory(1).records, s.memory(2).records, sum);
  };
  exec::CpuProfile profile;
  const auto [plain_1, plain_2, plain_sum] = fly(nullptr);
  const auto [profiled_1, profiled_2, profiled_sum] = fly(&profile);
  const auto plain = std::make_pair(plain_1, plain_2);
  const auto profiled = std::make_pair(profiled_1, profiled_2);
  CHECK(profiled_sum.quiet_ms == plain_sum.quiet_ms);  // the profile changes no span
  REQUIRE(plain.first.size() > 100);
  REQUIRE(plain.first.size() == profiled.first.size());
  REQUIRE(plain.second.size() == profiled.second.size());
  auto same = [](const exec::TelemetryRecord& x, const exec::TelemetryRecord& y) {
    return x.time == y.time && x.flags == y.flags && x.estimate == y.estimate && x.control == y.control &&
           x.on_ms == y.on_ms && x.truth == y.truth;
  };
  for (std::size_t i = 0; i < plain.first.size(); ++i) REQUIRE(same(plain.first[i], profiled.first[i]));
  for (std::size_t i = 0; i < plain.second.size(); ++i) REQUIRE(same(plain.second[i], profiled.second[i]));

  // Every part that runs in this flight took time; none is negative after the moves (telemetry
  // and mixing taken out of the control and background jobs that ran them), and together they
  // are at most the loop's whole time (the harness is what is left).
  std::int64_t sum = 0;
  for (int i = 0; i < exec::kProfileParts; ++i) {
    const auto part = static_cast<exec::ProfilePart>(i);
    INFO(exec::profile_part_name(part));
    if (part == exec::ProfilePart::Harness) {
      CHECK(profile.part(part) == 0);  // the loop does not time itself: bench speed derives it
      continue;
    }
    CHECK(profile.part(part) > 0);
    sum += profile.part(part);
  }
  CHECK(profile.total_ns > 0);
  CHECK(sum <= profile.total_ns);

  // The profile's own clock reads, which bench speed takes out: one per plant step inside the
  // plant's figure (a busy span's steps each timed, or a run of them the plant coasts in one, a
  // quiet span's in one to a few regions), one
  // per propulsion tick run of each of the two spheres (a span's idle and steady ticks are not
  // run), and two per timed region in all (the telemetry and mixing regions are the ones moved
  // out of an enclosing job).
  auto reads = [&](exec::ProfilePart p) { return profile.reads[static_cast<std::size_t>(p)]; };
  const auto busy = static_cast<std::uint64_t>(profiled_sum.busy_ms);
  const std::uint64_t stepped = 30000 - static_cast<std::uint64_t>(profiled_sum.quiet_ms) - busy;
  REQUIRE(profiled_sum.quiet_ms > 10000);  // most of the flight is quiet
  REQUIRE(busy > 0);                       // and some of its pulses' milliseconds are busy spans
  CHECK(profiled_sum.busy_ms == plain_sum.busy_ms);
  const auto busy_timed = busy - static_cast<std::uint64_t>(profiled_sum.busy_coasted_ms) + profiled_sum.busy_coasts;
  CHECK(profiled_sum.busy_coasted_ms == plain_sum.busy_coasted_ms);
  CHECK(reads(exec::ProfilePart::Plant) >= stepped + busy_timed + profiled_sum.quiet_spans);
  CHECK(reads(exec::ProfilePart::Plant) < stepped + busy_timed + 3 * profiled_sum.quiet_spans);
  CHECK(reads(exec::ProfilePart::Propulsion) == 2 * stepped);
  CHECK(reads(exec::ProfilePart::Harness) == 0);
  CHECK(profile.total_reads() ==
        2 * (profile.harness_reads + reads(exec::ProfilePart::Mixing) + reads(exec::ProfilePart::Telemetry)));
}
