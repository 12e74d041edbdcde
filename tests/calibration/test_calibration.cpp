// Offline beacon calibration end to end: a survey flown in simulation on the misplaced
// layout, recorded, calibrated; the answer checked against config/testbeds/iss_misplaced.yaml (the
// plant's truth, which the calibrator never reads). Also what it must refuse.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "simulation.hpp"
#include "spheres/calibration/job.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/math/rigid_alignment.hpp"
#include "../support/scratch.hpp"

using namespace spheres;
using namespace spheres::calibration;
namespace fs = std::filesystem;

namespace {

std::string temp_dir(const std::string& name) {
  const fs::path d = ::spheres::test::scratch_root("spheres_calibration") / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// Flies `table` with --record into dir/log (lockstep, deterministic).
std::string fly_and_record(const std::string& table, const std::string& dir,
                           const std::vector<config::Override>& overrides = {}) {
  sim::SimOptions o;
  o.table = table;
  o.overrides = overrides;
  o.record_dir = dir + "/log";
  sim::Simulation s(o);
  s.run();
  return o.record_dir;
}

const std::string kSurvey = std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/calibration_survey.yaml";

}  // namespace

TEST_CASE("a recorded survey calibrates the misplaced layout to the truth the plant flew", "[calibration]") {
  const std::string dir = temp_dir("survey");
  const std::string log = fly_and_record(kSurvey, dir);
  Job job;
  job.log_dir = log;
  job.testbed = "iss";
  job.out = dir + "/iss_calibrated.yaml";
  job.survey.max_seconds = 150.0;  // a quarter of the survey keeps the test short
  const JobResult r = run_job(job);
  REQUIRE(r.exit_code == kExitCalibrated);
  REQUIRE(r.result.ok);
  const Testbed truth = load_testbed(config::resolve("testbeds", "iss_misplaced"));
  const Testbed written = load_testbed(job.out);  // the file parses as a testbed, with the new keys
  double nominal_sq = 0.0, calibrated_sq = 0.0;
  for (std::size_t j = 0; j < 5; ++j) {
    const Vec3 t = truth.beacons[j].position;
    nominal_sq += (r.result.beacons[j].nominal - t).squaredNorm();
    calibrated_sq += (written.beacons[j].position - t).squaredNorm();
    // Timing offsets: truth 12–58 µs; the estimate within 10 µs (its 1σ is about 2 µs from 150 s).
    REQUIRE(std::fabs(written.beacons[j].timing_offset - truth.beacons[j].timing_offset) < 10e-6);
    REQUIRE(written.beacons[j].covariance.trace() > 0.0);
  }
  const double nominal_rms = std::sqrt(nominal_sq / 5), calibrated_rms = std::sqrt(calibrated_sq / 5);
  INFO("nominal " << nominal_rms << " m, calibrated " << calibrated_rms << " m");
  REQUIRE(nominal_rms > 0.015);     // the taped layout is 11–27 mm off
  REQUIRE(calibrated_rms < 0.002);  // requirement: ≤ 2 mm from 5 minutes; 150 s here
  REQUIRE(written.speed_of_sound() == Approx(truth.speed_of_sound()).epsilon(1e-3));
  // The rigid-aligned error cannot exceed the error in the testbed frame.
  std::vector<Vec3> est, tru;
  for (std::size_t j = 0; j < 5; ++j) {
    est.push_back(written.beacons[j].position);
    tru.push_back(truth.beacons[j].position);
  }
  REQUIRE(rigid_aligned_rms(est, tru) <= calibrated_rms + 1e-12);
  fs::remove_all(dir);
}

TEST_CASE("a sphere standing still cannot place the layout: the unobservable beacons are named, no file written",
          "[calibration]") {
  const std::string dir = temp_dir("still");
  const std::string log = fly_and_record(std::string(SPHERES_TEST_DATA_DIR) + "/calibration_still.yaml", dir);
  Job job;
  job.log_dir = log;
  job.testbed = "iss";
  job.out = dir + "/never.yaml";
  const JobResult r = run_job(job);
  REQUIRE(r.exit_code == kExitUnobservable);
  REQUIRE_FALSE(r.result.ok);
  REQUIRE_FALSE(r.result.unobservable.empty());
  REQUIRE_FALSE(fs::exists(job.out));
  fs::remove_all(dir);
}

TEST_CASE("a beacon no sphere ever hears is named before anything is solved", "[calibration]") {
  const std::string dir = temp_dir("deaf");
  // The still survey on a layout whose beacon 4 points into the floor.
  Job job;
  job.log_dir = fly_and_record(std::string(SPHERES_TEST_DATA_DIR) + "/calibration_still.yaml", dir,
                               {config::parse_override(std::string("simulation.true_testbed=") + SPHERES_TEST_DATA_DIR +
                                                       "/iss_beacon4_away.yaml")});
  job.testbed = "iss";
  job.out = dir + "/never.yaml";
  const JobResult r = run_job(job);
  REQUIRE(r.exit_code == kExitUnobservable);
  REQUIRE(r.result.unobservable == std::vector<int>{4});
  REQUIRE_THAT(r.result.message, Catch::Contains("heard fewer than"));
  REQUIRE_FALSE(fs::exists(job.out));
  fs::remove_all(dir);
}

TEST_CASE("calibration refuses bad logs with one located error", "[calibration]") {
  const std::string dir = temp_dir("bad");
  Job job;
  job.testbed = "iss";
  job.out = dir + "/x.yaml";
  SECTION("a missing folder") {
    job.log_dir = dir + "/nothing_here";
    REQUIRE_THROWS_AS(run_job(job), record::RawLogError);
  }
  SECTION("a folder without sensor logs") {
    job.log_dir = dir;
    REQUIRE_THROWS_WITH(run_job(job), Catch::Contains("no such sensor log"));
  }
  SECTION("a log flown with another testbed, and a corrupt byte") {
    const std::string log = fly_and_record(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/example1_waypoints.yaml", dir);
    job.log_dir = log;
    job.testbed = "lab";
    REQUIRE_THROWS_WITH(run_job(job), Catch::Contains("does not match --testbed 'lab'"));
    job.testbed = "iss";
    job.survey.vehicle = "prototype";
    REQUIRE_THROWS_WITH(run_job(job), Catch::Contains("sphere1.rawlog: record at byte 0") &&
                                          Catch::Contains("vehicle 'flight', which does not match --vehicle 'prototype'"));
    job.survey.vehicle.clear();
    {  // invert one byte in the middle of the records
      std::fstream f(log + "/sphere1.rawlog", std::ios::in | std::ios::out | std::ios::binary);
      const auto at = static_cast<std::streamoff>(fs::file_size(log + "/sphere1.rawlog") / 2);
      f.seekg(at);
      const char b = static_cast<char>(f.get());
      f.seekp(at);
      f.put(static_cast<char>(~b));
    }
    try {
      run_job(job);
      FAIL("a corrupt log was accepted");
    } catch (const record::RawLogError& e) {
      REQUIRE(e.offset() > 0);
      REQUIRE(std::string(e.what()).find("sphere1.rawlog: record at byte") != std::string::npos);
    }
  }
  REQUIRE_FALSE(fs::exists(job.out));
  fs::remove_all(dir);
}
