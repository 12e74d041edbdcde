// Raw session logs (docs/DESIGN.md §8): what a sphere's sensors delivered and what its propulsion was
// told, with onboard time stamps, for offline work such as beacon calibration (sphere_calibrate);
// in simulation the plant's truth goes to a separate file of the same container. The byte layout
// is specified in src/core/RAWLOG.md (format spheres-rawlog/1) and read independently by
// apps/read_rawlog.py (Python standard library, numpy optional).
//
// This is offline-side code: the writer allocates and does file I/O, so flight tasks never call it
// (exec::SessionRecorder queues records lock-free and a writer thread calls RawLogWriter).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spheres/config/yaml_node.hpp"
#include "spheres/hal/types.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::record {

constexpr const char* kFormat = "spheres-rawlog/1";  ///< header "format"; a reader refuses any other

enum class RecordType : std::uint16_t {
  Imu = 1,    ///< hal::ImuSample
  Ir = 2,     ///< hal::IrEvent
  Tof = 3,    ///< hal::TofFrame, the valid receptions only
  Valve = 4,  ///< a hal::ValveCommand and when it was issued
  Truth = 5,  ///< the plant's state of a sphere (simulation only, truth files)
  End = 6,    ///< trailer: record counts; a file without it was cut short
};

/// One time of flight: transmitter 0..7 (hal::TofFrame order), face 0..5, receiver 0..3.
struct Reception {
  std::uint8_t tx = 0, face = 0, rx = 0;
  double tof = 0.0;  ///< [s]
};

struct TofRecord {
  hal::Micros flash_t_us = 0;
  std::vector<Reception> receptions;
};

struct ValveRecord {
  hal::Micros issued_us = 0;  ///< onboard clock when the propulsion task issued it
  hal::ValveCommand command;
};

struct TruthRecord {
  hal::Micros t_us = 0;  ///< plant time
  std::array<double, 13> state{};  ///< [r v q ω] (B.1): position, velocity global; q scalar last; rate body
};

/// Trailer: how many records of each kind were written, and how many the recorder had to drop
/// (a real-time recorder drops rather than block a flight task; lockstep never drops).
struct EndRecord {
  std::uint64_t written = 0;
  std::uint64_t dropped = 0;
};

/// A log that cannot be read: one line "FILE: record at byte OFFSET: what" (exit 2 in the apps).
/// Derives from config::ConfigError so every front end already reports it as bad input.
class RawLogError : public config::ConfigError {
 public:
  RawLogError(const std::string& file, std::uint64_t offset, const std::string& what);
  std::uint64_t offset() const { return offset_; }

 private:
  std::uint64_t offset_;
};

/// Writes one log file: the header (a JSON object; `format` is set to kFormat), then records.
/// Every write is checked; a failed write, flush or close throws std::runtime_error naming the file.
class RawLogWriter {
 public:
  RawLogWriter(const std::string& path, nlohmann::json header);
  ~RawLogWriter();  ///< closes (with the trailer) if close() was not called; never throws
  RawLogWriter(const RawLogWriter&) = delete;
  RawLogWriter& operator=(const RawLogWriter&) = delete;

  void write(const hal::ImuSample& s);
  void write(const hal::IrEvent& e);
  void write(const hal::TofFrame& f);  ///< the valid receptions of the frame
  void write(const ValveRecord& v);
  void write(const TruthRecord& t);
  /// Writes the End record (written count, `dropped`) and closes the file.
  void close(std::uint64_t dropped = 0);
  std::uint64_t records() const { return records_; }
  const std::string& path() const { return path_; }

 private:
  void put(RecordType type, const std::vector<std::uint8_t>& payload);
  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t records_ = 0;
  std::uint64_t bytes_ = 0;  ///< written so far: the offset named in a write error
  std::vector<std::uint8_t> buf_;
};

/// Everything in one log, in file order per kind.
struct RawLog {
  std::string path;
  nlohmann::json header;
  std::vector<hal::ImuSample> imu;
  std::vector<hal::IrEvent> ir;
  std::vector<TofRecord> tof;
  std::vector<ValveRecord> valves;
  std::vector<TruthRecord> truth;
  EndRecord end;
};

/// The frame a ToF record came from: the receptions set valid, everything else zero.
hal::TofFrame to_frame(const TofRecord& r);

/// CRC-32 of the format (the zlib / PNG polynomial 0xEDB88320, reflected, initial and final
/// XOR 0xFFFFFFFF: what Python's zlib.crc32 computes); `crc` continues an earlier value.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

/// What a log's header says about its session (src/core/RAWLOG.md, "Header"). The apps fill it;
/// session_header() turns it into the JSON object, reading the vehicle and testbed files' text so
/// that a log is self-contained.
struct SessionInfo {
  std::string kind = "sensors";           ///< "sensors" | "truth"
  int sphere = 1;                         ///< 1..3
  std::optional<std::uint64_t> seed;      ///< the plant's seed (null when unknown: real hardware)
  std::string table;                      ///< maneuver table path as given
  const VehicleModel* vehicle = nullptr;  ///< the sphere's nominal vehicle
  const Testbed* testbed = nullptr;       ///< the nominal test bed the flight software uses
  const Testbed* true_testbed = nullptr;  ///< truth files: the plant's test bed
  std::string bias_table;                 ///< PADS range-bias table source ("" when none)
  double pads_global_rate_hz = 0.0;
  std::optional<double> imu_rate_hz;      ///< when known (simulation: the plant's IMU)
  std::optional<double> air_temperature_c;  ///< the session thermometer
  std::string recorder;                   ///< "sphere_sim" | "sphere_exec" | "sphere_plant"
};
nlohmann::json session_header(const SessionInfo& info);

/// Reads a whole log, checking the magic, the header's format version, every record's length and
/// checksum, field ranges (face < 6, …), time order within each kind, and the trailer. Throws
/// RawLogError (file and byte offset) for anything wrong, including a missing file.
RawLog read_rawlog(const std::string& path);

}  // namespace spheres::record
