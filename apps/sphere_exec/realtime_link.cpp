#include "realtime_link.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>

#include "spheres/hil/convert.hpp"

namespace spheres::hilnode {

RealtimeLink::RealtimeLink(hil::Participant& p, int sphere)
    : sphere_(sphere),
      valves_(p, sphere),
      ir_flash_(p, sphere),
      radio_tx_(p, sphere),
      report_(p, sphere),
      plant_(p, hil::kPlant),
      grants_(p, sphere,
              [this](const hil::wire::Grant& g) {
                if (g.sphere() != sphere_) {
                  rejected_.fetch_add(1);
                  return;
                }
                if (g.epoch_ns() != 0 && epoch_ns_.load() == 0) epoch_ns_.store(g.epoch_ns());
                if (g.end_of_run()) ended_.store(true, std::memory_order_release);
                bell_.ring();
              }),
      imu_in_(p, sphere, [this](const hil::wire::ImuSample& w) { on_event(w, imu_, &hal::HardwareListener::on_imu); }),
      ir_in_(p, sphere, [this](const hil::wire::IrEvent& w) { on_event(w, ir_, &hal::HardwareListener::on_ir); }),
      tof_in_(p, sphere, [this](const hil::wire::TofFrame& w) { on_event(w, tof_, &hal::HardwareListener::on_tof); }),
      radio_in_(p, sphere,
                [this](const hil::wire::RadioPacket& w) { on_event(w, radio_, &hal::HardwareListener::on_radio); }) {

  sender_ = std::thread([this] { sender_loop(); });
}

RealtimeLink::~RealtimeLink() {
  listener_.store(nullptr);
  sending_.store(false);
  send_wakeup_.post();
  sender_.join();
}

void RealtimeLink::sender_loop() {
  sched_param sp{};
  sp.sched_priority = exec::kLinkFifoPriority;
  pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);  // else normal priority, like the tasks' fallback
  while (sending_.load(std::memory_order_acquire)) {
    send_wakeup_.wait_for_ms(20);
    idle_.store(false);
    send_queued();
    idle_.store(true);
  }
  send_queued();  // whatever came last
}

void RealtimeLink::send_queued() {
  QueuedValves v;
  while (valve_queue_.pop(v)) {
    hil::to_wire(v.cmd, hil::Stamp{static_cast<std::uint8_t>(sphere_), 0, v.stamp_ms}, valve_sample_);
    valve_sample_.wall_ns(v.wall_ns);
    valves_.write(valve_sample_);
  }
  QueuedRadio r;
  while (radio_queue_.pop(r)) {
    if (!hil::to_wire(r.packet, hil::Stamp{static_cast<std::uint8_t>(sphere_), 0, r.stamp_ms}, radio_sample_)) {
      dropped_.fetch_add(1, std::memory_order_relaxed);  // malformed (length, channel, addresses)
      continue;
    }
    radio_sample_.wall_ns(r.wall_ns);
    radio_tx_.write(radio_sample_);
  }
  for (const std::uint32_t n = flashes_requested_.load(); flashes_sent_ != n; ++flashes_sent_) {
    hil::wire::IrFlashRequest f;
    f.stamp_ms(now_ms());
    ir_flash_.write(f);
  }
}

void RealtimeLink::drain_queued() {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (std::chrono::steady_clock::now() < until &&
         (!valve_queue_.empty() || !radio_queue_.empty() || flashes_sent_ != flashes_requested_.load() || !idle_.load())) {
    send_wakeup_.post();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

template <class W, class H>
void RealtimeLink::on_event(const W& w, H& scratch, void (hal::HardwareListener::*on)(const H&)) {
  if (w.sphere() != sphere_ || !hil::from_wire(w, scratch)) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  if (w.wall_ns() > 0) latency_.add_ns(monotonic_ns() - w.wall_ns());
  if (hal::HardwareListener* l = listener_.load(std::memory_order_acquire)) (l->*on)(scratch);
}

hal::Micros RealtimeLink::now_us() const {
  const std::int64_t e = epoch_ns_.load(std::memory_order_acquire);
  if (e == 0) return 0;
  return std::max<std::int64_t>(0, (monotonic_ns() - e) / 1000);
}

// The flight tasks' side: queue and wake the sender; never a DDS call (see the header).
void RealtimeLink::set_valves(const hal::ValveCommand& cmd) {
  QueuedValves q;
  q.stamp_ms = now_ms();
  q.wall_ns = monotonic_ns();
  q.cmd = cmd;
  if (!valve_queue_.push(q)) dropped_.fetch_add(1, std::memory_order_relaxed);
  send_wakeup_.post();
}

void RealtimeLink::request_ir_flash() {
  flashes_requested_.fetch_add(1, std::memory_order_release);
  send_wakeup_.post();
}

bool RealtimeLink::radio_send(const hal::RadioPacket& packet) {
  QueuedRadio q;
  q.stamp_ms = now_ms();
  q.wall_ns = monotonic_ns();
  q.packet = packet;
  q.packet.from = static_cast<std::uint8_t>(sphere_);
  const bool queued = radio_queue_.push(q);
  if (!queued) dropped_.fetch_add(1, std::memory_order_relaxed);
  send_wakeup_.post();
  return queued;
}

bool RealtimeLink::wait_plant(std::chrono::milliseconds t) {
  return grants_.wait_matched(1, t) && imu_in_.wait_matched(1, t) && ir_in_.wait_matched(1, t) &&
         tof_in_.wait_matched(1, t) && radio_in_.wait_matched(1, t) && valves_.writer().wait_matched(1, t) &&
         ir_flash_.writer().wait_matched(1, t) && radio_tx_.writer().wait_matched(1, t) &&
         report_.writer().wait_matched(1, t);
}

void RealtimeLink::report(bool done, bool last, std::uint32_t telemetry_seq) {
  hil::wire::Report r;
  r.reached_ms(now_ms());
  r.next_ms(hil::kNoNextAction);
  r.wake_until_ms(0);
  r.valve_seq(valves_.seq());
  r.ir_flash_seq(ir_flash_.seq());
  r.radio_seq(radio_tx_.seq());
  r.telemetry_seq(telemetry_seq);
  r.done(done);
  r.last(last);
  report_.write(r);
}

std::int64_t RealtimeLink::wait_start(const std::atomic<bool>& stop, std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (epoch_ns_.load() == 0) {
    if (stop.load() || std::chrono::steady_clock::now() >= until) return 0;
    report(false, false, 0);  // ready; repeated: the first may precede the plant's reader
    bell_.wait_for(std::chrono::milliseconds(100));
  }
  return epoch_ns_.load();
}

void RealtimeLink::final_report(bool done, std::uint32_t telemetry_seq) {
  drain_queued();  // the report's *_seq count every command the tasks issued
  report(done, true, telemetry_seq);
}

bool RealtimeLink::wait_plant_gone(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (grants_.matched() > 0) {
    if (std::chrono::steady_clock::now() >= until) return false;
    bell_.wait_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace spheres::hilnode
