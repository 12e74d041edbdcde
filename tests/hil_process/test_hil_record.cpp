// Raw session logs over the HIL: sphere_hil run --record DIR has every
// sphere_exec record its sensors and valve commands and sphere_plant the truth. Lockstep HIL flies
// byte for byte what sphere_sim flies, so the records (everything after each file's header) must be
// byte-identical to sphere_sim run --record's for the same table and seed. Serial, like the other
// process tests.
#include <catch2/catch.hpp>

#include <filesystem>

#include "process.hpp"
#include "spheres/record/rawlog.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres::test;

namespace {

std::string scratch(const std::string& name) { return ::spheres::test::scratch_dir("spheres_hil_record", name); }

/// A log's records: the bytes after magic, header length, header and header CRC.
std::string records(const std::string& bytes) {
  REQUIRE(bytes.size() > 16);
  std::size_t n = 0;
  for (int i = 3; i >= 0; --i) n = (n << 8) | static_cast<unsigned char>(bytes[8 + static_cast<std::size_t>(i)]);
  REQUIRE(bytes.size() > 16 + n);
  return bytes.substr(16 + n);
}

}  // namespace

TEST_CASE("sphere_hil run --record writes the raw logs sphere_sim run --record writes, record for record",
          "[hil][process][record]") {
  const std::string base = scratch("example1");
  const std::string table = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/example1_waypoints.yaml";
  const auto timeout = std::chrono::milliseconds(180000);
  REQUIRE(run({SPHERE_SIM_EXE, "run", table, "--seed", "7", "--out", base + "/sim", "--record", base + "/sim_rec",
               "--quiet"},
              base + "/sim.out", base + "/sim.err", timeout) == 0);
  const int rc = run({SPHERE_HIL_EXE, "run", table, "--seed", "7", "--out", base + "/hil", "--record", base + "/hil_rec",
                      "--quiet", "--domain", "121"},
                     base + "/hil.out", base + "/hil.err", timeout);
  INFO(read_file(base + "/hil.err"));
  REQUIRE(rc == 0);
  CHECK(read_file(base + "/hil.out").find(base + "/hil_rec") != std::string::npos);
  for (const char* f : {"/sphere1.rawlog", "/sphere1.truth.rawlog"}) {
    INFO(f);
    const spheres::record::RawLog s = spheres::record::read_rawlog(base + "/sim_rec" + f);
    const spheres::record::RawLog h = spheres::record::read_rawlog(base + "/hil_rec" + f);
    CHECK(h.imu.size() == s.imu.size());
    CHECK(h.tof.size() == s.tof.size());
    CHECK(h.truth.size() == s.truth.size());
    CHECK(h.end.dropped == 0);
    CHECK(h.header["seed"] == 7);  // sphere_hil told its sphere_exec the plant's seed
    CHECK(h.header["air_temperature_c"] == s.header["air_temperature_c"]);
    CHECK(h.header["recorder"] == (std::string(f).find("truth") != std::string::npos ? "sphere_plant" : "sphere_exec"));
    CHECK(records(read_file(base + "/hil_rec" + f)) == records(read_file(base + "/sim_rec" + f)));
  }
  CHECK(spheres::record::read_rawlog(base + "/sim_rec/sphere1.rawlog").imu.size() > 3000);
}
