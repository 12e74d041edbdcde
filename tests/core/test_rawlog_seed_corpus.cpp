// The seed corpus of tests/fuzz/fuzz_rawlog (written by tests/fuzz/make_corpus.py from
// src/core/RAWLOG.md, independently of RawLogWriter): after the target's mode byte, the whole
// logs are logs the reader accepts, with the records the generator put in, and the one cut short
// is refused. Seeds the reader refused would only exercise its first checks.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "../support/temp_file.hpp"
#include "spheres/record/rawlog.hpp"

using namespace spheres;

namespace {

// The seed's log file: its bytes after the mode byte, in a scratch file.
std::string seed_log(const std::string& name) {
  const auto path = std::filesystem::path(SPHERES_TEST_DATA_DIR) / ".." / "fuzz" / "corpus" / "rawlog" / name;
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(bytes.size() > 1);
  return bytes.substr(1);
}

}  // namespace

TEST_CASE("the raw log fuzz seeds are logs the reader accepts, with their records", "[core][rawlog][fuzz_seeds]") {
  for (const char* name : {"sensors.raw", "sensors_fixcrc.raw"}) {
    INFO(name);
    test::TempFile f("seed.rawlog", seed_log(name));
    const record::RawLog log = record::read_rawlog(f.path());
    CHECK(log.header["kind"] == "sensors");
    REQUIRE(log.imu.size() == 2);
    CHECK(log.imu[1].gyro_saturated == 4);
    REQUIRE(log.ir.size() == 1);
    CHECK(log.ir[0].source == 1);
    REQUIRE(log.tof.size() == 1);
    REQUIRE(log.tof[0].receptions.size() == 2);
    CHECK(log.tof[0].receptions[1].tx == 6);
    REQUIRE(log.valves.size() == 1);
    CHECK(log.valves[0].command.open_mask == 0x0801);
    CHECK(log.end.written == 5);
  }
  test::TempFile truth("truth.rawlog", seed_log("truth_fixcrc.raw"));
  const record::RawLog t = record::read_rawlog(truth.path());
  REQUIRE(t.truth.size() == 1);
  CHECK(t.truth[0].state[9] == 1.0);  // q4 of the identity attitude
  CHECK(t.end.dropped == 2);

  test::TempFile cut("cut.rawlog", seed_log("cut_short.raw"));
  CHECK_THROWS_AS(record::read_rawlog(cut.path()), record::RawLogError);
}
