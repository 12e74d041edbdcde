// The PADS master's IR flashes in telemetry (kFlagIrFlash): the record after each flash says so,
// once, and only the master's. The count is checked against the plant's own count of the flashes
// it was asked for (fired and ignored), the spacing against the global period (3.2.2).
#include <cmath>

#include <catch2/catch.hpp>

#include "scenario_support.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

TEST_CASE("the PADS master's records carry each IR flash once, the others' none", "[executive][telemetry]") {
  sim::Simulation s(test::lockstep_options(test::config_table("example2_formation.yaml")));
  s.run();
  const auto& master = s.memory(1).records;
  const auto& follower = s.memory(2).records;
  std::vector<double> flagged;
  for (const auto& r : master)
    if (r.flags & exec::kFlagIrFlash) flagged.push_back(r.time);
  int follower_flagged = 0;
  for (const auto& r : follower)
    if (r.flags & exec::kFlagIrFlash) ++follower_flagged;
  const auto& c = s.plant().counters();
  const auto asked = static_cast<long>(c.flashes + c.flashes_ignored);
  INFO("flagged records " << flagged.size() << ", flashes the plant was asked for " << asked);
  REQUIRE(asked > 100);  // example 2 flies 500 s at the default global rate of 1 Hz
  CHECK(follower_flagged == 0);
  // Every flash but one that came after the last record is in a record.
  CHECK((static_cast<long>(flagged.size()) == asked || static_cast<long>(flagged.size()) == asked - 1));
  // One flash per global period (1 s): consecutive flagged records are 1 s apart, give or take
  // the record's control period (0.1 s here; the flag rides on the next record).
  for (std::size_t i = 1; i < flagged.size(); ++i) {
    INFO("flagged records at " << flagged[i - 1] << " s and " << flagged[i] << " s");
    CHECK(std::abs(flagged[i] - flagged[i - 1] - 1.0) <= 0.1 + 1e-9);
  }
}
