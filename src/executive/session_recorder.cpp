#include "spheres/executive/session_recorder.hpp"

#include <chrono>
#include <cstdio>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>

#include "spheres/util/spsc_ring.hpp"

namespace spheres::exec {

const char* policy_name(RecordPolicy p) { return p == RecordPolicy::Lossless ? "lossless" : "realtime"; }

std::string raw_log_path(const std::string& dir, int sphere, bool truth) {
  return (dir.empty() ? std::string(".") : dir) + "/sphere" + std::to_string(sphere) + (truth ? ".truth" : "") + ".rawlog";
}

namespace detail {

/// The writer side shared by both recorders: a RawLogWriter and the thread that calls `drain`
/// until stopped. `drain(pump, final)` empties the rings through emit() and returns how many
/// records it took; `final` is set once no producer runs any more.
class LogPump {
 public:
  using Drain = std::function<std::size_t(LogPump&, bool final)>;

  LogPump(const std::string& path, nlohmann::json header, RecordPolicy policy, Drain drain)
      : writer_(path, with_policy(std::move(header), policy)),
        drain_(std::move(drain)),
        // Lossless (lockstep) runs far faster than real time and a producer may be waiting: look
        // often. Real time: every ring holds a second or more (valves: 1024 commands, even at one
        // per ms; IMU 10 s at 100 Hz; frames 8 s at 8 Hz), so waking every 5 ms is plenty.
        idle_(policy == RecordPolicy::Lossless ? std::chrono::microseconds(500) : std::chrono::microseconds(5000)) {
    stats_.path = path;
    thread_ = std::thread([this] { loop(); });
  }
  /// Stops if stop() was not called; an error then goes to stderr (a destructor cannot throw).
  ~LogPump() {
    if (stopped_) return;
    try {
      stop();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "error: %s\n", e.what());
    }
  }

  /// Writer thread only: one record to the file, or (after a write error) counted as dropped.
  template <class T>
  void emit(const T& record, std::uint64_t RecorderStats::*kind) {
    if (failed_.load(std::memory_order_relaxed)) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    try {
      writer_.write(record);
      ++(stats_.*kind);
    } catch (const std::exception& e) {
      error_ = e.what();
      failed_.store(true, std::memory_order_release);
      dropped_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  /// Producer side: a ring that stays full. Realtime drops; Lossless waits (yielding) until
  /// `has_room()`, unless the writer has failed. True when the caller may push.
  template <class HasRoom>
  bool make_room(RecordPolicy policy, HasRoom has_room) {
    if (has_room()) return true;
    if (policy == RecordPolicy::Realtime || gone()) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    waits_.fetch_add(1, std::memory_order_relaxed);
    while (!has_room()) {
      if (gone()) {
        dropped_.fetch_add(1, std::memory_order_relaxed);
        return false;
      }
      std::this_thread::yield();
    }
    return true;
  }

  RecorderStats stop() {
    if (!stopped_) {
      stopped_ = true;
      stopping_.store(true, std::memory_order_release);
      thread_.join();
      stats_.dropped = dropped_.load();
      stats_.waits = waits_.load();
      stats_.written = writer_.records();
      if (!failed_.load()) {
        try {
          writer_.close(stats_.dropped);
        } catch (const std::exception& e) {
          error_ = e.what();
          failed_.store(true);
        }
      }
    }
    if (failed_.load()) throw std::runtime_error(error_ + " (raw log incomplete)");
    return stats_;
  }

  /// Holding returns once the writer is outside drain(): from then on it takes nothing.
  void hold(bool h) {
    hold_.store(h);  // sequentially consistent with in_drain_ (a store-load handshake)
    if (h)
      while (in_drain_.load()) std::this_thread::yield();
  }
  const std::string& path() const { return writer_.path(); }
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  static nlohmann::json with_policy(nlohmann::json header, RecordPolicy policy) {
    if (header.is_object()) header["policy"] = policy_name(policy);
    return header;
  }
  /// Nobody will make room any more: the writer failed, or the recorder is stopping.
  bool gone() const {
    return failed_.load(std::memory_order_acquire) || stopping_.load(std::memory_order_acquire);
  }
  void loop() {
    for (;;) {
      const bool stopping = stopping_.load(std::memory_order_acquire);
      std::size_t n = 0;
      in_drain_.store(true);
      if (stopping || !hold_.load()) n = drain_(*this, stopping);
      in_drain_.store(false);
      if (n == 0) {
        if (stopping) return;
        std::this_thread::sleep_for(idle_);
      }
    }
  }

  record::RawLogWriter writer_;
  Drain drain_;
  std::chrono::microseconds idle_;  // the writer's sleep when the rings are empty
  RecorderStats stats_;
  std::atomic<bool> stopping_{false}, hold_{false}, in_drain_{false}, failed_{false};
  std::atomic<std::uint64_t> dropped_{0}, waits_{0};
  std::string error_;  // written by the writer thread before failed_, read after join
  bool stopped_ = false;
  std::thread thread_;
};

}  // namespace detail

// ---- SessionRecorder ----------------------------------------------------------------------------

namespace {

template <class T>
struct Queued {
  std::uint64_t seq = 0;
  T value{};
};

}  // namespace

struct SessionRecorder::Rings {
  util::SpscRing<Queued<hal::ImuSample>, kImuSlots> imu;
  util::SpscRing<Queued<hal::IrEvent>, kIrSlots> ir;
  util::SpscRing<Queued<hal::TofFrame>, kTofSlots> tof;
  util::SpscRing<Queued<record::ValveRecord>, kValveSlots> valves;
  std::atomic<std::uint64_t> seq{0};  // taken by producers once their ring has room
  std::uint64_t next = 0;             // writer: the sequence number to write next
  Queued<hal::TofFrame> tof_scratch;  // writer: a popped frame (too big for the stack each time)

  /// Writer: records in sequence order. A head past `next` means the record before it is still
  /// being queued by another thread: wait for it (unless final: nobody queues any more).
  std::size_t drain(detail::LogPump& pump, bool final) {
    std::size_t n = 0;
    for (;;) {
      constexpr std::uint64_t kNone = std::numeric_limits<std::uint64_t>::max();
      std::uint64_t best = kNone;
      int which = -1;
      auto consider = [&](const auto* head, int k) {
        if (head && head->seq < best) {
          best = head->seq;
          which = k;
        }
      };
      consider(imu.peek(), 0);
      consider(ir.peek(), 1);
      consider(tof.peek(), 2);
      consider(valves.peek(), 3);
      if (which < 0 || (best != next && !final)) return n;
      switch (which) {
        case 0: {
          Queued<hal::ImuSample> q;
          imu.pop(q);
          pump.emit(q.value, &RecorderStats::imu);
          break;
        }
        case 1: {
          Queued<hal::IrEvent> q;
          ir.pop(q);
          pump.emit(q.value, &RecorderStats::ir);
          break;
        }
        case 2:
          tof.pop(tof_scratch);
          pump.emit(tof_scratch.value, &RecorderStats::tof);
          break;
        default: {
          Queued<record::ValveRecord> q;
          valves.pop(q);
          pump.emit(q.value, &RecorderStats::valves);
          break;
        }
      }
      next = best + 1;
      ++n;
    }
  }
};

namespace {

template <class T, std::size_t N>
void enqueue(detail::LogPump& pump, RecordPolicy policy, std::atomic<std::uint64_t>& seq,
             util::SpscRing<Queued<T>, N>& ring, const T& value) {
  if (!pump.make_room(policy, [&ring] { return ring.size() < N; })) return;
  Queued<T> q;
  q.seq = seq.fetch_add(1, std::memory_order_relaxed);
  q.value = value;
  ring.push(q);  // cannot fail: only this thread pushes, and there was room
}

}  // namespace

SessionRecorder::SessionRecorder(hal::Hardware& hardware, const std::string& path, nlohmann::json header,
                                 RecordPolicy policy)
    : hw_(hardware), policy_(policy), rings_(std::make_unique<Rings>()) {
  Rings* r = rings_.get();
  pump_ = std::make_unique<detail::LogPump>(path, std::move(header), policy,
                                            [r](detail::LogPump& p, bool final) { return r->drain(p, final); });
}

SessionRecorder::~SessionRecorder() = default;  // the pump stops first (declared after the rings)

RecorderStats SessionRecorder::stop() { return pump_->stop(); }
const std::string& SessionRecorder::path() const { return pump_->path(); }
std::uint64_t SessionRecorder::dropped() const { return pump_->dropped(); }
void SessionRecorder::hold_writer(bool hold) { pump_->hold(hold); }

void SessionRecorder::set_listener(hal::HardwareListener* listener) {
  listener_.store(listener, std::memory_order_release);
  hw_.set_listener(listener ? this : nullptr);
}

void SessionRecorder::set_valves(const hal::ValveCommand& cmd) {
  const hal::Micros issued = hw_.now_us();
  hw_.set_valves(cmd);
  enqueue(*pump_, policy_, rings_->seq, rings_->valves, record::ValveRecord{issued, cmd});
}

void SessionRecorder::on_imu(const hal::ImuSample& sample) {
  if (hal::HardwareListener* l = listener_.load(std::memory_order_acquire)) l->on_imu(sample);
  enqueue(*pump_, policy_, rings_->seq, rings_->imu, sample);
}

void SessionRecorder::on_ir(const hal::IrEvent& event) {
  if (hal::HardwareListener* l = listener_.load(std::memory_order_acquire)) l->on_ir(event);
  enqueue(*pump_, policy_, rings_->seq, rings_->ir, event);
}

void SessionRecorder::on_tof(const hal::TofFrame& frame) {
  if (hal::HardwareListener* l = listener_.load(std::memory_order_acquire)) l->on_tof(frame);
  enqueue(*pump_, policy_, rings_->seq, rings_->tof, frame);
}

void SessionRecorder::on_radio(const hal::RadioPacket& packet) {
  if (hal::HardwareListener* l = listener_.load(std::memory_order_acquire)) l->on_radio(packet);
}

// ---- TruthRecorder ------------------------------------------------------------------------------

struct TruthRecorder::Ring {
  util::SpscRing<record::TruthRecord, kSlots> ring;
  std::size_t drain(detail::LogPump& pump) {
    std::size_t n = 0;
    record::TruthRecord t;
    while (ring.pop(t)) {
      pump.emit(t, &RecorderStats::truth);
      ++n;
    }
    return n;
  }
};

TruthRecorder::TruthRecorder(const std::string& path, nlohmann::json header, RecordPolicy policy)
    : policy_(policy), ring_(std::make_unique<Ring>()) {
  Ring* r = ring_.get();
  pump_ = std::make_unique<detail::LogPump>(path, std::move(header), policy,
                                            [r](detail::LogPump& p, bool) { return r->drain(p); });
}

TruthRecorder::~TruthRecorder() = default;

void TruthRecorder::record(const record::TruthRecord& t) {
  auto& ring = ring_->ring;
  if (!pump_->make_room(policy_, [&ring] { return ring.size() < kSlots; })) return;
  ring.push(t);
}

RecorderStats TruthRecorder::stop() { return pump_->stop(); }
const std::string& TruthRecorder::path() const { return pump_->path(); }
void TruthRecorder::hold_writer(bool hold) { pump_->hold(hold); }

}  // namespace spheres::exec
