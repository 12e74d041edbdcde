// `sphere_sim run --record DIR`: recording does not change the flight (the
// telemetry CSVs are byte-identical with and without it), and the raw logs hold what the sensors
// delivered and what the propulsion was told, checked against figures the run reports itself
// (duration, the plant's valve-open time) and against the format's independent Python reader.
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "spheres/record/rawlog.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres;

namespace {

const std::string kSource = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/..";
const std::string kReader = kSource + "/apps/read_rawlog.py";

std::string text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::set<std::string> csvs(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".csv") out.insert(e.path().filename().string());
  return out;
}

/// python3 apps/read_rawlog.py FILE: exit code and its JSON summary (or its message).
test::CommandResult python_reader(const std::string& file) { return test::run_command("python3 " + kReader + " " + file); }

}  // namespace

TEST_CASE("run --record: the same telemetry, and raw logs of every IMU sample, flash, frame, valve command and truth",
          "[apps][run][record]") {
  const fs::path dir = ::spheres::test::scratch_root("spheres-record");
  fs::remove_all(dir);
  const std::string table = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/example1_waypoints.yaml";
  const std::string a = (dir / "A").string(), b = (dir / "B").string(), rec = (dir / "R").string();
  const std::string sim = SPHERE_SIM_EXE;
  REQUIRE(test::run_command(sim + " run " + table + " --quiet --out " + a).exit_code == 0);
  const test::CommandResult r = test::run_command(sim + " run " + table + " --quiet --record " + rec + " --out " + b);
  INFO(r.out);
  REQUIRE(r.exit_code == 0);
  const std::string sensors = rec + "/sphere1.rawlog", truth_file = rec + "/sphere1.truth.rawlog";
  CHECK_THAT(r.out, Catch::Contains(sensors) && Catch::Contains(truth_file));  // it says where the logs went

  // Recording does not change the flight.
  const auto files = csvs(a);
  REQUIRE(!files.empty());
  REQUIRE(files == csvs(b));
  for (const std::string& f : files) {
    INFO(f);
    CHECK(text(a + "/" + f) == text(b + "/" + f));
  }

  const auto summary = nlohmann::json::parse(text(b + "/summary.json"));
  const double seconds = summary["run"]["sim_seconds"];
  const auto ms = static_cast<std::int64_t>(std::llround(seconds * 1000.0));
  const record::RawLog log = record::read_rawlog(sensors);
  const record::RawLog truth = record::read_rawlog(truth_file);

  // Headers: versioned, self-contained.
  CHECK(log.header["format"] == "spheres-rawlog/1");
  CHECK(log.header["kind"] == "sensors");
  CHECK(truth.header["kind"] == "truth");
  CHECK(log.header["sphere"] == 1);
  CHECK(log.header["seed"] == summary["run"]["seed"]);
  CHECK(log.header["recorder"] == "sphere_sim");
  CHECK(log.header["policy"] == "lossless");
  const std::string vehicle_source = log.header["vehicle"]["source"];
  CHECK(log.header["vehicle"]["yaml"] == text(vehicle_source));
  const std::string testbed_source = log.header["testbed"]["source"];
  CHECK(log.header["testbed"]["yaml"] == text(testbed_source));
  CHECK(truth.header["true_testbed"]["source"] == testbed_source);  // no simulation.true_testbed in this table
  CHECK(log.header["air_temperature_c"].is_number());

  // IMU at 100 Hz over the whole flight, evenly spaced.
  const auto expected_imu = static_cast<long>(std::floor(seconds * 100.0));
  CHECK(std::labs(static_cast<long>(log.imu.size()) - expected_imu) <= 1);
  for (std::size_t k = 1; k < log.imu.size(); ++k) REQUIRE(log.imu[k].t_us - log.imu[k - 1].t_us == 10000);
  // One IR event per flash, and its frame of times of flight stamped with it.
  REQUIRE(!log.ir.empty());
  REQUIRE(log.tof.size() == log.ir.size());
  for (std::size_t k = 0; k < log.ir.size(); ++k) {
    CHECK(log.tof[k].flash_t_us == log.ir[k].t_us);
    CHECK(log.ir[k].source == 1);
    CHECK(!log.tof[k].receptions.empty());
  }
  // Valve commands: integrating their masks over time gives the plant's own valve-open time.
  REQUIRE(!log.valves.empty());
  double open_ms = 0.0;
  for (std::size_t k = 0; k < log.valves.size(); ++k) {
    const hal::ValveCommand& c = log.valves[k].command;
    const hal::Millis until = k + 1 < log.valves.size() ? log.valves[k + 1].command.at_ms : ms;
    open_ms += static_cast<double>(__builtin_popcount(c.open_mask)) * static_cast<double>(until - c.at_ms);
    REQUIRE(log.valves[k].issued_us <= c.at_ms * 1000);  // issued no later than it acts
  }
  const double plant_open_s = summary["spheres"][0]["propellant_thruster_seconds"];
  CHECK(plant_open_s > 1.0);
  CHECK(open_ms * 1e-3 == Approx(plant_open_s).margin(0.01));
  // Truth every 10 ms.
  REQUIRE(truth.truth.size() == static_cast<std::size_t>(ms / 10));
  for (std::size_t k = 0; k < truth.truth.size(); ++k)
    REQUIRE(truth.truth[k].t_us == static_cast<hal::Micros>(10000 * (k + 1)));
  CHECK(log.end.dropped == 0);
  CHECK(truth.end.dropped == 0);

  // The independent Python reader agrees.
  for (const record::RawLog* l : {&log, &truth}) {
    const test::CommandResult p = python_reader(l->path);
    INFO(p.out);
    REQUIRE(p.exit_code == 0);
    const auto j = nlohmann::json::parse(p.out);
    CHECK(j["counts"]["imu"] == l->imu.size());
    CHECK(j["counts"]["ir"] == l->ir.size());
    CHECK(j["counts"]["tof"] == l->tof.size());
    CHECK(j["counts"]["valves"] == l->valves.size());
    CHECK(j["counts"]["truth"] == l->truth.size());
    CHECK(j["written"] == l->end.written);
    CHECK(j["dropped"] == 0);
    CHECK(j["header"]["format"] == "spheres-rawlog/1");
  }
  CHECK(nlohmann::json::parse(python_reader(sensors).out)["last_us"]["imu"] == log.imu.back().t_us);
  // … and refuses a damaged copy with a located message and exit 2.
  std::string bytes = text(sensors);
  std::size_t header_length = 0;  // u32 little-endian at byte 8
  for (int i = 3; i >= 0; --i) header_length = (header_length << 8) | static_cast<unsigned char>(bytes[8 + static_cast<std::size_t>(i)]);
  const std::size_t first_payload = 16 + header_length + 8;
  bytes[first_payload + 10] = static_cast<char>(bytes[first_payload + 10] ^ 0x10);
  const std::string bad = rec + "/damaged.rawlog";
  std::ofstream(bad, std::ios::binary) << bytes;
  const test::CommandResult p = python_reader(bad);
  CHECK(p.exit_code == 2);
  CHECK_THAT(p.out, Catch::StartsWith(bad + ": record at byte " + std::to_string(first_payload - 8) + ": CRC mismatch"));
  CHECK_THROWS_AS(record::read_rawlog(bad), record::RawLogError);
  fs::remove_all(dir);
}
