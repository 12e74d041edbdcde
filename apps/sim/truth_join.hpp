// The true state joined into telemetry outside flight code (docs/DESIGN.md §7: under HIL the truth
// lives in sphere_plant, not in the executive). The plant side records the truth of every
// millisecond into a short history; a sink in front of the real one fills each record's truth
// from the millisecond its control job ran (TelemetryRecord::onboard_ms). Real time: one writer
// (the hardware thread), readers on the background thread, each slot behind a seqlock; the
// history is long enough that a record is written long before its slot is reused.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "spheres/executive/telemetry.hpp"
#include "spheres/hal/types.hpp"
#include "spheres/util/seqlock.hpp"

namespace spheres::sim {

class TruthHistory {
 public:
  /// Milliseconds kept: in real time ≈ 4 s (the background thread drains the telemetry ring within
  /// 10 ms, with room for a stall); in lockstep the background task drains it every 10 ms, so 64
  /// are plenty, and a history that small stays in the cache the plant's step works in.
  static constexpr int kRealtimeMillis = 4096, kLockstepMillis = 64;
  explicit TruthHistory(int millis) : millis_(millis), slots_(4 * static_cast<std::size_t>(millis)) {}

  /// Hardware thread: the truth of sphere `id` (1..3) at onboard millisecond `ms`.
  void record(int id, hal::Millis ms, const std::array<double, kStateSize>& state) {
    slots_[slot(id, ms)].store(Entry{ms, state});
  }
  /// The truth at `ms`, if it is still in the history.
  bool find(int id, hal::Millis ms, std::array<double, kStateSize>& out) const {
    if (id < 1 || id > 3 || ms < 0) return false;
    const Entry e = slots_[slot(id, ms)].load();
    if (e.ms != ms) return false;
    out = e.state;
    return true;
  }

 private:
  struct Entry {
    hal::Millis ms = -1;
    std::array<double, kStateSize> state{};
  };
  std::size_t slot(int id, hal::Millis ms) const {
    return static_cast<std::size_t>(id) * static_cast<std::size_t>(millis_) + static_cast<std::size_t>(ms % millis_);
  }
  int millis_;
  std::vector<util::SeqLock<Entry>> slots_;  // [sphere id][ms % millis_], allocated before flight
};

/// A telemetry sink that fills the truth, then hands the record on.
class TruthJoiningSink final : public exec::TelemetrySink {
 public:
  TruthJoiningSink(const TruthHistory& truth, exec::TelemetrySink& next) : truth_(truth), next_(next) {}
  void begin_test(int sphere, int test) override { next_.begin_test(sphere, test); }
  void write(const exec::TelemetryRecord& r) override {
    exec::TelemetryRecord joined = r;
    joined.has_truth = truth_.find(r.sphere, r.onboard_ms, joined.truth);
    next_.write(joined);
  }
  void flush() override { next_.flush(); }
  void close() override { next_.close(); }

 private:
  const TruthHistory& truth_;
  exec::TelemetrySink& next_;
};

}  // namespace spheres::sim
