// sphere_exec's hardware in real time over DDS (docs/DESIGN.md §7): the plant ticks at
// 1 kHz by the wall clock and owns time; this side runs the unchanged RealtimeScheduler on the
// plant's epoch (the start grant carries the CLOCK_MONOTONIC instant of tick 0, shared by every
// process on the host), so the propulsion tick of ms k reads k and its valve command reaches the
// plant before the step that integrates [k, k + 1] (half a millisecond later).
// Events arrive on Fast DDS threads and go straight to the vehicle's listener (which only pushes
// into its rings and posts the PADS wake-up). Commands do not go on DDS from the task that issues
// them: a Fast DDS write allocates (measured: every valve command of the propulsion task, every
// radio packet and flash request of the background task), which no flight task may do
// after start. The tasks push them into lock-free rings and post a semaphore; the link's sender
// thread (kLinkFifoPriority, above the flight tasks, like a bus driver) writes them, stamped with
// the time they were issued. Sensor events are timed from their wall_ns to here (same host: one
// monotonic clock).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "latency.hpp"
#include "doorbell.hpp"
#include "heartbeat.hpp"
#include "inbox.hpp"
#include "spheres/hal/hardware.hpp"
#include "spheres/hal/stepped_hardware.hpp"
#include "spheres/executive/realtime_scheduler.hpp"
#include "spheres/util/spsc_ring.hpp"

namespace spheres::hilnode {

class RealtimeLink final : public hal::Hardware, public hal::Clock {
 public:
  RealtimeLink(hil::Participant& participant, int sphere);
  ~RealtimeLink() override;

  bool wait_plant(std::chrono::milliseconds timeout);
  /// Reports ready (every 100 ms) until the plant's start grant comes; returns its epoch, or 0
  /// when `stop` was set or `timeout` passed.
  std::int64_t wait_start(const std::atomic<bool>& stop, std::chrono::milliseconds timeout);
  bool ended() const { return ended_.load(std::memory_order_acquire); }
  /// The last report (after the vehicle flushed): telemetry count and the end-of-run flag.
  void final_report(bool done, std::uint32_t telemetry_seq);
  bool wait_plant_gone(std::chrono::milliseconds timeout);
  const LatencyHistogram& event_latency() const { return latency_; }
  std::uint64_t samples_rejected() const { return rejected_.load(); }
  /// Commands a full ring refused (the sender fell behind): each one counted, none blocked.
  std::uint64_t commands_dropped() const { return dropped_.load(); }
  /// The plant's heartbeat lapsed (it was alive, and is not): it is gone.
  bool plant_gone() { return plant_.gone(); }

  // --- hal::Hardware / hal::Clock -------------------------------------------------------------
  hal::Micros now_us() const override;
  hal::Millis now_ms() const override { return now_us() / 1000; }
  void set_listener(hal::HardwareListener* listener) override { listener_.store(listener); }
  void set_valves(const hal::ValveCommand& cmd) override;
  void request_ir_flash() override;
  bool radio_send(const hal::RadioPacket& packet) override;

 private:
  template <class W, class H>
  void on_event(const W& w, H& scratch, void (hal::HardwareListener::*on)(const H&));
  void report(bool done, bool last, std::uint32_t telemetry_seq);
  void sender_loop();
  void send_queued();
  /// Waits (≤ 1 s) until the sender has written everything queued (before the last report).
  void drain_queued();

  struct Queued {  // a command with the onboard ms and wall time it was issued at
    hal::Millis stamp_ms = 0;
    std::int64_t wall_ns = 0;
  };
  struct QueuedValves : Queued {
    hal::ValveCommand cmd;
  };
  struct QueuedRadio : Queued {
    hal::RadioPacket packet;
  };

  int sphere_;
  std::atomic<std::int64_t> epoch_ns_{0};
  std::atomic<bool> ended_{false};
  std::atomic<hal::HardwareListener*> listener_{nullptr};
  std::atomic<std::uint64_t> rejected_{0};
  LatencyHistogram latency_;
  Doorbell bell_;
  // Scratch samples of the DDS threads (one per reader: each reader's callbacks are serialised).
  hal::ImuSample imu_{};
  hal::IrEvent ir_{};
  hal::TofFrame tof_{};
  hal::RadioPacket radio_{};
  hil::wire::ValveCommand valve_sample_{};
  hil::wire::RadioPacket radio_sample_{};
  Outbox<hil::Stream::valves> valves_;
  Outbox<hil::Stream::ir_flash> ir_flash_;
  Outbox<hil::Stream::radio_tx> radio_tx_;
  Outbox<hil::Stream::report> report_;
  util::SpscRing<QueuedValves, 256> valve_queue_;  // producer: the propulsion task
  util::SpscRing<QueuedRadio, 64> radio_queue_;    // producer: the background task
  std::atomic<std::uint32_t> flashes_requested_{0};
  std::uint32_t flashes_sent_ = 0;
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<bool> sending_{true};
  std::atomic<bool> idle_{true};
  exec::Wakeup send_wakeup_;
  std::thread sender_;
  PeerWatch plant_;
  // Readers last: they deliver as soon as they exist, and are deleted first.
  hil::Reader<hil::Stream::grant> grants_;
  hil::Reader<hil::Stream::imu> imu_in_;
  hil::Reader<hil::Stream::ir> ir_in_;
  hil::Reader<hil::Stream::tof> tof_in_;
  hil::Reader<hil::Stream::radio_rx> radio_in_;
};

}  // namespace spheres::hilnode
