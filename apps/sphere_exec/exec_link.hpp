// sphere_exec's hardware in lockstep over DDS (docs/DESIGN.md §7): one vehicle's
// hal::Hardware whose events come from sphere_plant and whose commands go to it, and the
// hal::SteppedHardware the unchanged LockstepScheduler steps. The plant owns simulated time and
// grants windows; this side runs every task of every millisecond of a window exactly as the
// in-process lockstep does, then reports how far it got and what it will command next.
//
// The protocol (conservative synchronisation, as in discrete-event simulation):
//   report: after the last millisecond R of a window the link asks the vehicle what it will do
//     before it must run again: next_ms N (Vehicle::next_unforeseen_ms), the valve commands of
//     (R, N) (Vehicle::preview_valves, sent now with their at_ms) and wake_until_ms (a sensor event
//     delivered before it could still close valves early). The plant steps on without waiting
//     while no node can act, so a round trip costs one per control period or radio exchange, not
//     one per millisecond.
//   grant: the plant has stepped to G and sent every event up to G (their counts ride in the
//     grant); the link waits until it holds them, then lets the scheduler run up to G.
//   revision: a wake event may legitimately change a foreseen valve command (the volume rule);
//     the link then sends the actual command (or a cancel) for that millisecond, which voids the
//     foreseen ones from there on. The plant has not stepped past it (it stopped at the wake).
// Nothing here allocates after construction; the link runs on the lockstep's one thread, except
// the inboxes' DDS listener threads, which only push into rings.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

#include "heartbeat.hpp"
#include "inbox.hpp"
#include "spheres/executive/lockstep_scheduler.hpp"
#include "spheres/executive/vehicle.hpp"
#include "spheres/hal/hardware.hpp"
#include "spheres/hal/stepped_hardware.hpp"

namespace spheres::hilnode {

struct LinkCounters {
  std::uint64_t windows = 0;          ///< grants run
  std::uint64_t revisions = 0;        ///< foreseen valve commands revised after a wake event
  std::uint64_t rejected = 0;         ///< samples refused (wrong node, old seq, from_wire false, stale stamp)
  std::uint64_t foreseen_sent = 0;    ///< valve commands sent ahead
};

class ExecLink final : public hal::Hardware, public hal::SteppedHardware {
 public:
  ExecLink(hil::Participant& participant, int sphere);

  /// Wires the vehicle and its scheduler (both built with this link as their hardware).
  void attach(const exec::Vehicle& vehicle, const exec::LockstepScheduler& scheduler);
  /// Waits until the plant's endpoints match ours (both ways), at most `timeout`.
  bool wait_plant(std::chrono::milliseconds timeout);
  /// The scheduler's stop predicate, called before every millisecond: inside a window false at
  /// once; at its end it reports, then waits for the next grant (false) or the end of the run
  /// (true). Throws std::runtime_error when the plant is gone or the wires lost samples.
  bool window_end(bool done_flag);
  /// After the run: the last report (the vehicle has flushed its telemetry).
  void final_report(bool done_flag, std::uint32_t telemetry_seq);
  void set_telemetry_seq(const std::uint32_t* seq) { telemetry_seq_ = seq; }
  /// How long the plant may make no progress (its heartbeat's tick stands still) while this node
  /// waits for a grant before the run counts as hung.
  void set_progress_timeout(std::chrono::milliseconds t) { grant_timeout_ = t; }
  /// A flag (set by a signal handler) that ends the wait for a grant: window_end() returns true.
  void set_stop_flag(const std::atomic<bool>* flag) { stop_flag_ = flag; }
  /// After the last report: waits until the plant has left (its grant writer is gone) or `timeout`.
  bool wait_plant_gone(std::chrono::milliseconds timeout);
  const LinkCounters& counters() const { return counters_; }
  std::uint64_t samples_rejected() const;

  // --- hal::Hardware ------------------------------------------------------------------------
  hal::Micros now_us() const override { return now_ * 1000; }
  void set_listener(hal::HardwareListener* listener) override { listener_ = listener; }
  void set_valves(const hal::ValveCommand& cmd) override;
  void request_ir_flash() override;
  bool radio_send(const hal::RadioPacket& packet) override;

  // --- hal::SteppedHardware -----------------------------------------------------------------
  hal::Millis now_ms() const override { return now_; }
  void step_1ms() override;

 private:
  static constexpr std::size_t kForesight = 1024;  ///< valve commands sent ahead at most
  void check_foreseen();  ///< the commands of now_ against those sent ahead
  void send_report(bool done_flag, bool last);
  void publish_valves(const hal::ValveCommand& cmd, bool cancel);
  template <class InboxT, class Hal>
  void deliver(InboxT& inbox, Hal& scratch, void (hal::HardwareListener::*on)(const Hal&));

  int sphere_;
  Doorbell bell_;
  Inbox<hil::Stream::grant, 64> grants_;
  Inbox<hil::Stream::imu, 512> imu_;
  Inbox<hil::Stream::ir, 64> ir_;
  Inbox<hil::Stream::tof, 32> tof_;
  Inbox<hil::Stream::radio_rx, 128> radio_rx_;
  Outbox<hil::Stream::valves> valves_;
  Outbox<hil::Stream::ir_flash> ir_flash_;
  Outbox<hil::Stream::radio_tx> radio_tx_;
  Outbox<hil::Stream::report> report_;
  PeerWatch plant_;

  const exec::Vehicle* vehicle_ = nullptr;
  const exec::LockstepScheduler* scheduler_ = nullptr;
  hal::HardwareListener* listener_ = nullptr;
  const std::uint32_t* telemetry_seq_ = nullptr;
  hal::Millis now_ = 0;
  hal::Millis granted_ = 0;
  bool end_of_run_ = false;
  hil::wire::Grant pending_grant_{};
  bool have_pending_grant_ = false;

  // Valve commands sent ahead for (now_, foreseen_until_), oldest first.
  std::array<hal::ValveCommand, kForesight> foreseen_{};
  std::size_t foreseen_head_ = 0, foreseen_count_ = 0;
  hal::Millis foreseen_until_ = 0;  ///< exclusive
  std::array<hal::ValveCommand, kForesight> scratch_{};
  bool issued_now_ = false;          ///< set_valves was called in millisecond now_
  hal::ValveCommand issued_{};
  std::chrono::milliseconds grant_timeout_{30000};
  const std::atomic<bool>* stop_flag_ = nullptr;
  hal::TofFrame tof_scratch_{};
  std::uint64_t stale_ = 0, refused_ = 0;
  LinkCounters counters_;
  hil::wire::ValveCommand valve_sample_{};
  hil::wire::RadioPacket radio_sample_{};
  hil::wire::Report report_sample_{};
};

}  // namespace spheres::hilnode
