#include "spheres/executive/telemetry.hpp"

#include <filesystem>
#include <stdexcept>

namespace spheres::exec {
namespace {
const char* kStateNames[kStateSize] = {"x", "y", "z", "vx", "vy", "vz", "q1", "q2", "q3", "q4", "wx", "wy", "wz"};
}

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::Off: return "off";
    case Phase::Idle: return "idle";
    case Phase::StationKeeping: return "station_keeping";
    case Phase::Test: return "test";
    case Phase::NullingVelocity: return "nulling_velocity";
  }
  return "off";
}

CsvSink::CsvSink(std::string directory) : dir_(std::move(directory)) { std::filesystem::create_directories(dir_); }

CsvSink::~CsvSink() { close(); }

std::string CsvSink::header() {
  std::string h = "time,command_ms,sphere,test,maneuver,phase,test_time,maneuver_time,flags";
  for (const char* prefix : {"est_", "tgt_", "err_"})
    for (const char* n : kStateNames) h += std::string(",") + prefix + n;
  for (const char* n : {"fx", "fy", "fz", "tx", "ty", "tz"}) h += std::string(",u_") + n;
  for (int i = 1; i <= 12; ++i) h += ",on" + std::to_string(i);
  for (const char* t : {"propulsion", "pads", "control", "background"}) h += std::string(",overruns_") + t;
  for (const char* t : {"propulsion", "pads", "control", "background"}) h += std::string(",skipped_") + t;
  h += ",reacquisitions";
  for (const char* n : kStateNames) h += std::string(",true_") + n;
  return h;
}

void CsvSink::begin_test(int sphere, int test) {
  close();
  const std::string path = dir_ + "/sphere" + std::to_string(sphere) + "_test" + std::to_string(test) + "_" +
                           std::to_string(++count_) + ".csv";
  file_ = std::fopen(path.c_str(), "w");
  if (!file_) throw std::runtime_error("cannot write telemetry file " + path);
  files_.push_back(path);
  std::fprintf(file_, "%s\n", header().c_str());
}

void CsvSink::write(const TelemetryRecord& r) {
  if (!file_) return;
  std::fprintf(file_, "%.3f,%lld,%d,%d,%d,%s,%.3f,%.3f,%u", r.time, static_cast<long long>(r.command_ms), r.sphere,
               r.test, r.maneuver, phase_name(r.phase), r.test_time, r.maneuver_time, r.flags);
  for (const auto* a : {&r.estimate, &r.target, &r.error})
    for (double x : *a) std::fprintf(file_, ",%.6g", x);
  for (double x : r.control) std::fprintf(file_, ",%.6g", x);
  for (auto ms : r.on_ms) std::fprintf(file_, ",%d", ms);
  for (auto n : r.overruns) std::fprintf(file_, ",%u", n);
  for (auto n : r.skipped) std::fprintf(file_, ",%u", n);
  std::fprintf(file_, ",%u", r.reacquisitions);
  for (double x : r.truth) {
    if (r.has_truth) std::fprintf(file_, ",%.6g", x);
    else std::fprintf(file_, ",");
  }
  std::fprintf(file_, "\n");
}

void CsvSink::flush() {
  if (file_) std::fflush(file_);
}

void CsvSink::close() {
  if (file_) {
    std::fclose(file_);
    file_ = nullptr;
  }
}

}  // namespace spheres::exec
