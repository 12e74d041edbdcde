// A rogue publisher on the HIL wires: while a lockstep session flies example 1, a
// participant of the test writes malformed and out-of-order samples on the session's topics, both
// ways: IMU samples for another sphere, with seq 0 or far ahead, with non-finite readings, time
// going backwards; radio packets with an oversize payload; valve commands with bits beyond the
// twelve thrusters; reports far ahead. Every one must be counted and dropped: the run ends as it
// would have (telemetry byte-identical to sphere_sim run) and summary.json counts the rejections.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <thread>

#include <nlohmann/json.hpp>

#include "process.hpp"
#include "spheres/hil/participant.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres;
using namespace spheres::test;

TEST_CASE("a rogue publisher's malformed and out-of-order samples are counted and dropped, never trusted",
          "[hil][process][rogue]") {
  const fs::path base = ::spheres::test::scratch_dir("spheres_hil_rogue", "session");
  const std::string table = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/example1_waypoints.yaml";
  REQUIRE(run({SPHERE_SIM_EXE, "run", table, "--out", (base / "sim").string(), "--quiet"}, (base / "s.out").string(),
              (base / "s.err").string(), std::chrono::seconds(120)) == 0);

  hil::ParticipantOptions po;
  po.domain_id = 113;
  po.name = "rogue";
  hil::Participant rogue(po);
  hil::Writer<hil::Stream::imu> imu(rogue, 1);
  hil::Writer<hil::Stream::radio_tx> radio(rogue, 1);
  hil::Writer<hil::Stream::valves> valves(rogue, 1);
  hil::Writer<hil::Stream::report> report(rogue, 1);
  std::atomic<bool> running{true};
  std::atomic<int> written{0};
  std::thread writer([&] {
    std::uint32_t k = 0;
    while (running.load()) {
      ++k;
      hil::wire::ImuSample s;
      s.sphere(2);  // another sphere's sample on sphere 1's topic
      s.seq(k);
      imu.write(s);
      s.sphere(1);
      s.seq(0);  // never a valid seq
      imu.write(s);
      s.seq(1000000 + k);  // far ahead: would shut the real writer out if taken
      imu.write(s);
      s.seq(2);
      s.stamp_ms(-5);  // time going backwards, and a reading no IMU makes
      s.accel({std::nan(""), 0.0, 0.0});
      imu.write(s);
      hil::wire::RadioPacket r;
      r.sphere(1);
      r.seq(k);
      r.from(1);
      r.length(200);  // oversize payload
      radio.write(r);
      hil::wire::ValveCommand v;
      v.sphere(1);
      v.seq(k);
      v.open_mask(0xF000);  // bits beyond the twelve thrusters
      valves.write(v);
      hil::wire::Report rep;
      rep.sphere(1);
      rep.seq(5000000 + k);
      rep.reached_ms(1 << 30);
      report.write(rep);
      written.fetch_add(7);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  const int rc = run({SPHERE_HIL_EXE, "run", table, "--out", (base / "hil").string(), "--quiet", "--domain", "113"},
                     (base / "h.out").string(), (base / "h.err").string(), std::chrono::seconds(120));
  running.store(false);
  writer.join();
  INFO(read_file((base / "h.err").string()));
  REQUIRE(rc == 0);
  CHECK(written.load() > 100);
  CHECK(read_file((base / "hil/sphere1_test1_1.csv").string()) == read_file((base / "sim/sphere1_test1_1.csv").string()));
  const auto j = nlohmann::json::parse(read_file((base / "hil/summary.json").string()));
  const auto& h = j.at("hil").at("spheres").at(0);
  CHECK(h.at("samples_rejected_by_exec").get<std::uint64_t>() > 0);
  CHECK(h.at("samples_rejected_by_plant").get<std::uint64_t>() > 0);
}
