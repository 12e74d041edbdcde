// Telemetry (docs/DESIGN.md §9, 5.2.5): the control task writes one fixed-size record per control
// period into a lock-free ring; the background task drains the ring to the sinks — a CSV file per
// begin-test and an in-memory sink for tests. A full ring drops the record and counts it; a task
// never blocks on telemetry.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "spheres/model/state.hpp"
#include "spheres/sci/types.hpp"
#include "spheres/util/spsc_ring.hpp"

namespace spheres::exec {

enum TelemetryFlag : std::uint32_t {
  kFlagControlEnabled = 1U << 0,   ///< ctrl.fDoControl
  kFlagThrustersEnabled = 1U << 1,
  kFlagTestRunning = 1U << 2,
  kFlagTestDone = 1U << 3,         ///< nulling residual velocity after the test
  kFlagStationKeeping = 1U << 4,
  kFlagLeftVolume = 1U << 5,
  kFlagAborted = 1U << 6,
  kFlagManeuverTerminated = 1U << 7,
  kFlagGlobalFix = 1U << 8,        ///< the estimator has had a global update
  kFlagGyroSaturated = 1U << 9,    ///< the last IMU sample had a gyro at its range (PADS knows it)
  kFlagIrFlash = 1U << 10,         ///< as PADS master it fired an IR flash since the previous record (3.2.2)
};

/// What the control task is doing (housekeeping, B.3.6 / Fig. 4-5); in every telemetry row and
/// in the vehicle's status.
enum class Phase : std::uint8_t { Off, Idle, StationKeeping, Test, NullingVelocity };
const char* phase_name(Phase p);  ///< "off", "idle", "station_keeping", "test", "nulling_velocity"

struct TelemetryRecord {
  double time = 0.0;             ///< test-bed time [s]
  std::int64_t command_ms = 0;   ///< onboard ms the on-times below start counting (propulsion)
  std::int64_t onboard_ms = 0;   ///< onboard ms of the control job that wrote the record
  double test_time = 0.0;
  double maneuver_time = 0.0;
  std::uint8_t sphere = 0;
  std::uint8_t test = 0;
  std::uint8_t maneuver = 0;    ///< 0 outside a test maneuver (station keeping, nulling, idle)
  Phase phase = Phase::Off;
  std::uint32_t flags = 0;
  std::array<double, kStateSize> estimate{};
  std::array<double, kStateSize> target{};
  std::array<double, kStateSize> error{};
  std::array<double, kControlSize> control{};
  std::array<std::int16_t, 12> on_ms{};
  std::array<std::uint32_t, 4> overruns{};  ///< per task so far: propulsion, pads, control, background
  std::array<std::uint32_t, 4> skipped{};   ///< periods each task let pass after overruns, so far
  std::uint32_t reacquisitions = 0;         ///< PADS restarts from its memoryless fix so far
  bool has_truth = false;
  std::array<double, kStateSize> truth{};  ///< simulation only, joined outside flight code (the harness)
};

using TelemetryRing = util::SpscRing<TelemetryRecord, 1024>;

/// What the control task knows at the end of a control job beside the estimate and its step's
/// outputs: the record's clocks, its housekeeping phase and the vehicle's latches and counters.
struct RecordSource {
  double time = 0.0;             ///< spheresTime [s]
  std::int64_t command_ms = 0;   ///< start of the last thruster command
  std::int64_t onboard_ms = 0;
  double test_time = 0.0;
  double maneuver_time = 0.0;
  int sphere = 0;
  int test = 0;
  int maneuver = 0;              ///< the maneuver running (meaningful in Phase::Test only)
  Phase phase = Phase::Off;
  bool thrusters_enabled = false;  ///< the propulsion task's enable
  bool left_volume = false;
  bool aborted = false;
  bool global_fix = false;
  bool gyro_saturated = false;
  bool ir_flash = false;  ///< an IR flash was fired since the previous record
  std::uint64_t reacquisitions = 0;
  std::array<std::uint32_t, 4> overruns{};
  std::array<std::uint32_t, 4> skipped{};
};

/// The record of one control job: the flags follow from the phase and the latches, the maneuver
/// is 0 outside a test maneuver, the states are in Table B.1's order.
TelemetryRecord make_record(const RecordSource& s, const State& estimate, const sci::ControlOutputs& out);

class TelemetrySink {
 public:
  virtual ~TelemetrySink() = default;
  virtual void begin_test(int sphere, int test) = 0;
  virtual void write(const TelemetryRecord& r) = 0;
  virtual void flush() = 0;
  virtual void close() = 0;
};

/// Passes on at most one record per `period_ms` of onboard time (--telemetry-rate): the first
/// record of each period on the onboard clock's grid, and always the first after a test begins,
/// so that a long run's files stay within a budget (the control rate writes about 6 KB/s per
/// sphere). Decimates in front of the file, never the flight software's own ring.
class DecimatingSink final : public TelemetrySink {
 public:
  DecimatingSink(std::int64_t period_ms, TelemetrySink& next) : period_ms_(period_ms), next_(next) {}
  void begin_test(int sphere, int test) override {
    last_bucket_ = -1;
    next_.begin_test(sphere, test);
  }
  void write(const TelemetryRecord& r) override {
    const std::int64_t bucket = r.onboard_ms / period_ms_;
    if (bucket <= last_bucket_) return;
    last_bucket_ = bucket;
    next_.write(r);
  }
  void flush() override { next_.flush(); }
  void close() override { next_.close(); }

 private:
  std::int64_t period_ms_;
  TelemetrySink& next_;
  std::int64_t last_bucket_ = -1;
};

/// Keeps everything in memory (tests).
class MemorySink final : public TelemetrySink {
 public:
  void begin_test(int sphere, int test) override { tests.emplace_back(sphere, test); }
  void write(const TelemetryRecord& r) override { records.push_back(r); }
  void flush() override {}
  void close() override {}
  std::vector<std::pair<int, int>> tests;
  std::vector<TelemetryRecord> records;
};

/// What a telemetry CSV column holds, for readers that type the columns (the Python module):
/// Real numbers may be empty (the truth columns of a record without truth), Integer ones never.
enum class ColumnKind { Real, Integer, Text };
struct TelemetryColumn {
  std::string name;
  ColumnKind kind;
};
/// Every column of CsvSink's files, in order; CsvSink::header() is their names joined by commas.
std::vector<TelemetryColumn> telemetry_columns();

/// One CSV file per begin-test: <dir>/sphere<S>_test<T>_<n>.csv (n counts repeats of a test),
/// header of named columns, flushed on flush() and closed on close() or destruction. Each file is
/// new (util::create_new_file: an existing name or a symlink is refused), and a write, flush or
/// close that fails throws std::runtime_error naming the file (a full disk, a removed folder).
class CsvSink final : public TelemetrySink {
 public:
  explicit CsvSink(std::string directory);
  ~CsvSink() override;
  CsvSink(const CsvSink&) = delete;
  CsvSink& operator=(const CsvSink&) = delete;
  void begin_test(int sphere, int test) override;
  void write(const TelemetryRecord& r) override;
  void flush() override;
  void close() override;
  const std::vector<std::string>& files() const { return files_; }
  static std::string header();

 private:
  void check(const char* what);
  std::string dir_;
  std::string path_;  ///< the open file's
  std::FILE* file_ = nullptr;
  std::vector<std::string> files_;
  int count_ = 0;
};

}  // namespace spheres::exec
