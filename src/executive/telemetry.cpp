#include "spheres/executive/telemetry.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string_view>

#include "spheres/executive/housekeeping.hpp"
#include "spheres/util/output_file.hpp"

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

TelemetryRecord make_record(const RecordSource& s, const State& estimate, const sci::ControlOutputs& out) {
  TelemetryRecord r;
  r.time = s.time;
  r.command_ms = s.command_ms;
  r.onboard_ms = s.onboard_ms;
  r.test_time = s.test_time;
  r.maneuver_time = s.maneuver_time;
  r.sphere = static_cast<std::uint8_t>(s.sphere);
  r.test = static_cast<std::uint8_t>(s.test);
  r.phase = s.phase;
  r.maneuver = static_cast<std::uint8_t>(s.phase == Phase::Test ? s.maneuver : 0);
  std::uint32_t f = 0;
  if (controlling(s.phase)) f |= kFlagControlEnabled;
  if (s.thrusters_enabled) f |= kFlagThrustersEnabled;
  if (s.phase == Phase::Test) f |= kFlagTestRunning;
  if (s.phase == Phase::NullingVelocity) f |= kFlagTestDone;
  if (s.phase == Phase::StationKeeping) f |= kFlagStationKeeping;
  if (s.left_volume) f |= kFlagLeftVolume;
  if (s.aborted) f |= kFlagAborted;
  if (out.terminate) f |= kFlagManeuverTerminated;
  if (s.global_fix) f |= kFlagGlobalFix;
  if (s.gyro_saturated) f |= kFlagGyroSaturated;
  if (s.ir_flash) f |= kFlagIrFlash;
  r.flags = f;
  r.reacquisitions = static_cast<std::uint32_t>(s.reacquisitions);
  r.estimate = estimate.to_array();
  r.target = out.target.to_array();
  r.error = out.error.to_array();
  for (int i = 0; i < kControlSize; ++i) r.control[static_cast<std::size_t>(i)] = out.control[i];
  for (std::size_t j = 0; j < r.on_ms.size(); ++j) r.on_ms[j] = static_cast<std::int16_t>(out.on_times_ms[j]);
  r.overruns = s.overruns;
  r.skipped = s.skipped;
  return r;
}

CsvSink::CsvSink(std::string directory) : dir_(std::move(directory)) { std::filesystem::create_directories(dir_); }

CsvSink::~CsvSink() {
  if (file_) std::fclose(file_);  // unchecked only here: a caller that cares has called close()
}

std::vector<TelemetryColumn> telemetry_columns() {
  using K = ColumnKind;
  std::vector<TelemetryColumn> c{{"time", K::Real},        {"command_ms", K::Integer}, {"sphere", K::Integer},
                                 {"test", K::Integer},     {"maneuver", K::Integer},   {"phase", K::Text},
                                 {"test_time", K::Real},   {"maneuver_time", K::Real}, {"flags", K::Integer}};
  for (const char* prefix : {"est_", "tgt_", "err_"})
    for (const char* n : kStateNames) c.push_back({std::string(prefix) + n, K::Real});
  for (const char* n : {"fx", "fy", "fz", "tx", "ty", "tz"}) c.push_back({std::string("u_") + n, K::Real});
  for (int i = 1; i <= 12; ++i) c.push_back({"on" + std::to_string(i), K::Integer});
  for (const char* t : {"propulsion", "pads", "control", "background"}) c.push_back({std::string("overruns_") + t, K::Integer});
  for (const char* t : {"propulsion", "pads", "control", "background"}) c.push_back({std::string("skipped_") + t, K::Integer});
  c.push_back({"reacquisitions", K::Integer});
  for (const char* n : kStateNames) c.push_back({std::string("true_") + n, K::Real});
  return c;
}

std::string CsvSink::header() {
  std::string h;
  for (const TelemetryColumn& c : telemetry_columns()) h += (h.empty() ? "" : ",") + c.name;
  return h;
}

void CsvSink::begin_test(int sphere, int test) {
  close();
  const std::string path = dir_ + "/sphere" + std::to_string(sphere) + "_test" + std::to_string(test) + "_" +
                           std::to_string(++count_) + ".csv";
  file_ = util::create_new_file(path);  // a new file only: never a stale CSV or a planted symlink
  path_ = path;
  files_.push_back(path);
  std::fprintf(file_, "%s\n", header().c_str());
  check("write");
}

namespace {

// After a failed write the file ends wherever the disk filled up, often mid-row. Cut it back to
// its last complete row, so that what was written is still a well-formed CSV. Best effort: on a
// disk that is also unreadable the file stays as it is.
void cut_to_last_row(std::FILE* f) {
  const int fd = ::fileno(f);
  struct stat st {};
  if (fd < 0 || ::fstat(fd, &st) != 0 || st.st_size <= 0) return;
  std::array<char, 8192> tail{};  // rows are under 1 KB
  const off_t from = std::max<off_t>(0, st.st_size - static_cast<off_t>(tail.size()));
  const ssize_t n = ::pread(fd, tail.data(), static_cast<std::size_t>(st.st_size - from), from);
  if (n <= 0) return;
  for (ssize_t i = n - 1; i >= 0; --i)
    if (tail[static_cast<std::size_t>(i)] == '\n') {
      if (::ftruncate(fd, from + i + 1) != 0) return;
      return;
    }
}

}  // namespace

// Every record is checked (ferror is a flag test): a full disk or a vanished folder stops the run
// with the file named, instead of a CSV that silently ends mid-row.
void CsvSink::check(const char* what) {
  if (!file_ || !std::ferror(file_)) return;
  const int err = errno;
  cut_to_last_row(file_);
  std::fclose(file_);
  file_ = nullptr;
  throw std::runtime_error("cannot " + std::string(what) + " telemetry file " + path_ + ": " +
                           (err ? std::strerror(err) : "I/O error"));
}

namespace {

// A row is built in one buffer and written at once. Numbers go in the shortest form that reads back
// to the same value (std::to_chars: a double's shortest round-trip digits), so a comparison with the
// truth has no 6-digit floor and the same record gives the same bytes on every run; and it costs a
// fraction of printf's format parsing.
class Row {
 public:
  template <typename T>
  void number(T x) {
    const auto r = std::to_chars(at_, end_, x);
    at_ = r.ptr;
  }
  void text(const char* s) {
    while (*s && at_ < end_) *at_++ = *s++;
  }
  void comma() { put(','); }
  void put(char c) {
    if (at_ < end_) *at_++ = c;
  }
  std::string_view view() const { return {buf_.data(), static_cast<std::size_t>(at_ - buf_.data())}; }

 private:
  // 73 columns: at most 24 characters a double, 11 an integer, with the commas well under 4 KB.
  std::array<char, 4096> buf_{};
  char* at_ = buf_.data();
  char* const end_ = buf_.data() + buf_.size();
};

}  // namespace

void CsvSink::write(const TelemetryRecord& r) {
  if (!file_) return;
  Row row;
  row.number(r.time);
  row.comma();
  row.number(static_cast<long long>(r.command_ms));
  for (int x : {static_cast<int>(r.sphere), static_cast<int>(r.test), static_cast<int>(r.maneuver)}) {
    row.comma();
    row.number(x);
  }
  row.comma();
  row.text(phase_name(r.phase));
  for (double x : {r.test_time, r.maneuver_time}) {
    row.comma();
    row.number(x);
  }
  row.comma();
  row.number(r.flags);
  for (const auto* a : {&r.estimate, &r.target, &r.error})
    for (double x : *a) {
      row.comma();
      row.number(x);
    }
  for (double x : r.control) {
    row.comma();
    row.number(x);
  }
  for (auto ms : r.on_ms) {
    row.comma();
    row.number(static_cast<int>(ms));
  }
  for (const auto* a : {&r.overruns, &r.skipped})
    for (auto n : *a) {
      row.comma();
      row.number(n);
    }
  row.comma();
  row.number(r.reacquisitions);
  for (double x : r.truth) {
    row.comma();
    if (r.has_truth) row.number(x);
  }
  row.put('\n');
  const std::string_view v = row.view();
  std::fwrite(v.data(), 1, v.size(), file_);
  check("write");
}

void CsvSink::flush() {
  if (!file_) return;
  std::fflush(file_);
  check("write");
}

void CsvSink::close() {
  if (!file_) return;
  std::FILE* f = file_;
  file_ = nullptr;
  errno = 0;
  const bool ok = std::fflush(f) == 0 && !std::ferror(f);
  const int err = errno;
  if (!ok) cut_to_last_row(f);
  if (std::fclose(f) != 0 || !ok)
    throw std::runtime_error("cannot write telemetry file " + path_ + ": " + std::strerror(ok ? errno : err));
}

}  // namespace spheres::exec
