// Raw session logs from a flying vehicle (docs/DESIGN.md §8, format in src/core/RAWLOG.md).
//
// SessionRecorder is a hal::Hardware decorator: the Vehicle is built on it instead of on the real
// hardware. Every call goes on to the wrapped hardware unchanged and in the same order; it puts
// itself in as the hardware's listener and hands every event on unchanged. On the way it copies
// IMU samples, IR events, ToF frames and valve commands (with the onboard time of the set_valves
// call) into preallocated lock-free SPSC rings, one per kind (each kind has one producer thread:
// events come from the hardware's thread, valve commands from the propulsion task), and a writer
// thread of its own drains them into a record::RawLogWriter. The producer side allocates nothing,
// takes no lock and does no I/O.
//
// Records carry a sequence number taken when they are queued, and the writer writes them in that
// order: in lockstep (one thread) the file is a deterministic function of the flight.
//
// Policies: Lossless (lockstep: a producer whose ring is full yields until the writer has made
// room; lockstep is not real time, and a raw log must not lose data) and Realtime (a full ring
// drops the record and counts it; the count goes into the End record). stop() drains everything,
// writes the End record and closes; a write error is kept and thrown by stop() naming the file
// and byte (it never passes silently; after one, producers no longer wait and records are counted
// as dropped).
//
// TruthRecorder is the same queue and writer for the plant's truth (one ring, one producer: the
// simulation's hardware thread).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "spheres/hal/hardware.hpp"
#include "spheres/record/rawlog.hpp"

namespace spheres::exec {

enum class RecordPolicy : std::uint8_t { Lossless, Realtime };

const char* policy_name(RecordPolicy p);  ///< "lossless" | "realtime"

/// Where a session's logs go in DIR: sphereN.rawlog (sensors), sphereN.truth.rawlog (truth).
std::string raw_log_path(const std::string& dir, int sphere, bool truth = false);

/// What a recorder wrote, after stop().
struct RecorderStats {
  std::string path;
  std::uint64_t written = 0;   ///< records before the End record
  std::uint64_t dropped = 0;   ///< Realtime: rings full; either policy: after a write error
  std::uint64_t waits = 0;     ///< Lossless: times a producer found its ring full and waited
  std::uint64_t imu = 0, ir = 0, tof = 0, valves = 0, truth = 0;  ///< written, per kind
};

namespace detail {
class LogPump;
}

class SessionRecorder final : public hal::Hardware, public hal::HardwareListener {
 public:
  static constexpr std::size_t kImuSlots = 1024;    ///< 10 s of IMU at 100 Hz
  static constexpr std::size_t kIrSlots = 64;
  static constexpr std::size_t kTofSlots = 64;      ///< a frame is 1.6 kB
  static constexpr std::size_t kValveSlots = 1024;

  /// Opens `path` and writes `header` (a JSON object, record::session_header) with "policy" added;
  /// starts the writer thread. Throws std::runtime_error when the file cannot be created.
  SessionRecorder(hal::Hardware& hardware, const std::string& path, nlohmann::json header, RecordPolicy policy);
  ~SessionRecorder() override;  ///< stop() if not called; never throws (an error goes to stderr)
  SessionRecorder(const SessionRecorder&) = delete;
  SessionRecorder& operator=(const SessionRecorder&) = delete;

  /// Drains every ring, writes the End record (with the drop count) and closes the file; joins
  /// the writer. Throws std::runtime_error "PATH: write failed at byte N: …" after a write error.
  /// Call it once the flight's threads have stopped; a second call returns the same stats.
  RecorderStats stop();
  const std::string& path() const;
  RecordPolicy policy() const { return policy_; }
  std::uint64_t dropped() const;
  /// Tests: while held the writer drains nothing (a stalled disk), so the rings fill.
  void hold_writer(bool hold);

  // --- hal::Hardware: forwarded unchanged --------------------------------------------------------
  hal::Micros now_us() const override { return hw_.now_us(); }
  void set_listener(hal::HardwareListener* listener) override;
  void set_valves(const hal::ValveCommand& cmd) override;  ///< recorded with now_us() of this call
  void request_ir_flash() override { hw_.request_ir_flash(); }
  bool radio_send(const hal::RadioPacket& packet) override { return hw_.radio_send(packet); }

  // --- hal::HardwareListener: forwarded unchanged, then recorded ------------------------------------
  void on_imu(const hal::ImuSample& sample) override;
  void on_ir(const hal::IrEvent& event) override;
  void on_tof(const hal::TofFrame& frame) override;
  void on_radio(const hal::RadioPacket& packet) override;  ///< not recorded

 private:
  struct Rings;
  hal::Hardware& hw_;
  RecordPolicy policy_;
  std::atomic<hal::HardwareListener*> listener_{nullptr};
  std::unique_ptr<Rings> rings_;
  std::unique_ptr<detail::LogPump> pump_;
};

class TruthRecorder {
 public:
  static constexpr std::size_t kSlots = 1024;  ///< 10 s at one state per 10 ms

  TruthRecorder(const std::string& path, nlohmann::json header, RecordPolicy policy);
  ~TruthRecorder();
  TruthRecorder(const TruthRecorder&) = delete;
  TruthRecorder& operator=(const TruthRecorder&) = delete;

  /// Producer side (one thread): no allocation, no lock, no I/O.
  void record(const record::TruthRecord& t);
  RecorderStats stop();  ///< as SessionRecorder::stop
  const std::string& path() const;
  void hold_writer(bool hold);

 private:
  struct Ring;
  RecordPolicy policy_;
  std::unique_ptr<Ring> ring_;
  std::unique_ptr<detail::LogPump> pump_;
};

}  // namespace spheres::exec
