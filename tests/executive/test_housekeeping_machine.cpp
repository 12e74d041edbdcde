// Housekeeping as a state machine (B.3.6, Fig. 4-5, 4.2.4): the transition table written out
// here by hand from the reference's rules, and the diagram next to the code checked against it.
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include <catch2/catch.hpp>

#include "spheres/executive/housekeeping.hpp"

using namespace spheres;
using namespace spheres::exec;

namespace {

constexpr Phase kPhases[] = {Phase::Off, Phase::Idle, Phase::StationKeeping, Phase::Test, Phase::NullingVelocity};
using E = HousekeepingEvent;
constexpr E kEvents[] = {E::PowerOn,      E::PowerOff,      E::Enable,           E::BeginTest,     E::Abort,
                         E::LeftVolume,   E::ThrusterFault, E::SequenceFinished, E::VelocityNulled};

using Edge = std::tuple<std::string, std::string, std::string>;  // from, event, to

std::set<Edge> edges_of_function() {
  std::set<Edge> out;
  for (Phase p : kPhases)
    for (E e : kEvents)
      if (const auto to = housekeeping_next(p, e)) out.insert({phase_name(p), housekeeping_event_name(e), phase_name(*to)});
  return out;
}

// The edges of the README's Mermaid state diagram: lines `a --> b: e1, e2` ([*] is the start).
std::set<Edge> edges_of_diagram(const std::string& path) {
  std::ifstream in(path);
  REQUIRE(in.good());
  std::set<Edge> out;
  std::string line;
  bool inside = false;
  while (std::getline(in, line)) {
    if (line.rfind("```mermaid", 0) == 0) inside = true;
    else if (line.rfind("```", 0) == 0) inside = false;
    const auto arrow = line.find("-->"), colon = line.find(':');
    if (!inside || arrow == std::string::npos || colon == std::string::npos) continue;
    std::istringstream s(line.substr(0, colon));
    std::string from, op, to;
    s >> from >> op >> to;
    std::istringstream labels(line.substr(colon + 1));
    std::string event;
    while (std::getline(labels, event, ',')) {
      event.erase(0, event.find_first_not_of(' '));
      out.insert({from, event, to});
    }
  }
  return out;
}

}  // namespace

TEST_CASE("housekeeping follows the reference's rules in every phase", "[executive][housekeeping]") {
  const auto next = [](Phase p, E e) { return housekeeping_next(p, e); };
  // Off: only power on does anything; power off when off is nothing new.
  for (E e : kEvents)
    REQUIRE(next(Phase::Off, e) == (e == E::PowerOn ? std::optional<Phase>(Phase::Idle) : std::nullopt));
  // Power off from any phase that is on.
  for (Phase p : {Phase::Idle, Phase::StationKeeping, Phase::Test, Phase::NullingVelocity}) {
    REQUIRE(next(p, E::PowerOff) == Phase::Off);
    REQUIRE_FALSE(next(p, E::PowerOn));  // already on
    REQUIRE(next(p, E::BeginTest) == Phase::Test);  // begin test N starts test N from anywhere
  }
  // 4.2.4 rule 1: enable → station keeping where the sphere is; a running test is not disturbed.
  REQUIRE(next(Phase::Idle, E::Enable) == Phase::StationKeeping);
  REQUIRE(next(Phase::StationKeeping, E::Enable) == Phase::StationKeeping);
  REQUIRE_FALSE(next(Phase::Test, E::Enable));
  REQUIRE_FALSE(next(Phase::NullingVelocity, E::Enable));
  // Abort, leaving the volume (rule 2) and a thruster fault stop control from every controlling
  // phase; idle stays idle.
  for (E e : {E::Abort, E::LeftVolume, E::ThrusterFault}) {
    for (Phase p : {Phase::StationKeeping, Phase::Test, Phase::NullingVelocity}) REQUIRE(next(p, e) == Phase::Idle);
    REQUIRE_FALSE(next(Phase::Idle, e));
  }
  // Rule 3: the end of the sequence → null residual velocity → control off.
  REQUIRE(next(Phase::Test, E::SequenceFinished) == Phase::NullingVelocity);
  REQUIRE(next(Phase::NullingVelocity, E::VelocityNulled) == Phase::Idle);
  for (Phase p : {Phase::Idle, Phase::StationKeeping, Phase::NullingVelocity}) REQUIRE_FALSE(next(p, E::SequenceFinished));
  for (Phase p : {Phase::Idle, Phase::StationKeeping, Phase::Test}) REQUIRE_FALSE(next(p, E::VelocityNulled));
  // controlling() is the set of phases that fly maneuvers.
  REQUIRE_FALSE(controlling(Phase::Off));
  REQUIRE_FALSE(controlling(Phase::Idle));
  REQUIRE(controlling(Phase::StationKeeping));
  REQUIRE(controlling(Phase::Test));
  REQUIRE(controlling(Phase::NullingVelocity));
}

TEST_CASE("the housekeeping diagram in src/executive/README.md is the transition function's", "[executive][housekeeping]") {
  const std::set<Edge> drawn = edges_of_diagram(SPHERES_TEST_DATA_DIR "/../../src/executive/README.md");
  const std::set<Edge> coded = edges_of_function();
  for (const Edge& e : coded) {
    INFO("in housekeeping_next, not in the diagram: " << std::get<0>(e) << " -" << std::get<1>(e) << "-> " << std::get<2>(e));
    REQUIRE(drawn.count(e) == 1);
  }
  for (const Edge& e : drawn) {
    INFO("in the diagram, not in housekeeping_next: " << std::get<0>(e) << " -" << std::get<1>(e) << "-> " << std::get<2>(e));
    REQUIRE(coded.count(e) == 1);
  }
  REQUIRE(coded.size() == 22);  // 1 + 2 + 4 + 1 + 1 + 3 × 3 + 4, counted on Fig. 4-5 and 4.2.4
}
