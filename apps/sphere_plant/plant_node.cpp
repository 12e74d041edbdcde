#include "plant_node.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "heartbeat.hpp"
#include "inbox.hpp"
#include "latency.hpp"
#include "node_options.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/executive/flight_software.hpp"
#include "spheres/executive/session_recorder.hpp"
#include "spheres/executive/tasks.hpp"
#include "spheres/executive/thruster_fault_detector.hpp"
#include "spheres/hil/convert.hpp"
#include "spheres/plant/plant.hpp"
#include "spheres/util/run_directory.hpp"
#include "telemetry_wire.hpp"
#include "spheres/math/constants.hpp"

namespace spheres::hilnode {
namespace {

using hal::Millis;
constexpr Millis kNever = std::numeric_limits<Millis>::max();

[[noreturn]] void protocol_error(const std::string& what) { throw std::runtime_error("lockstep: " + what); }

void sleep_until_ns(std::int64_t t) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t / 1000000000LL);
  ts.tv_nsec = static_cast<long>(t % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// The plant stands for the hardware: above every flight task (tasks.hpp), where permitted. Its DDS
// entities (and their threads) were made before, at normal priority (MACHINE.md).
bool set_plant_priority() {
  sched_param sp{};
  sp.sched_priority = exec::kPlantFifoPriority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}
void restore_normal_priority() {
  sched_param sp{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
}

/// What the plant knows of one node's progress (from its latest complete report).
struct NodeSync {
  Millis reached = 0;     ///< every task up to here has run
  Millis next = 1;        ///< first ms not foreseen
  Millis wake_until = 0;  ///< sensor events before it wake the node
  Millis granted = 0;
  bool done = false, last = false;
  std::uint32_t telemetry_seq = 0;
  std::deque<Millis> radio_events, sensor_events;  ///< delivery ms after `reached`, ascending

  /// The first ms whose commands are not yet known.
  Millis known_until() const {
    Millis u = next;
    for (Millis s : radio_events)
      if (s > reached) {
        u = std::min(u, s + 1);
        break;
      }
    for (Millis s : sensor_events)
      if (s > reached && s < wake_until) {
        u = std::min(u, s + 1);
        break;
      }
    return u;
  }
  void accept(const hil::wire::Report& r) {
    if (r.reached_ms() < reached) protocol_error("a report went back in time");
    reached = r.reached_ms();
    next = r.next_ms();
    wake_until = r.wake_until_ms();
    done = r.done();
    last = r.last();
    telemetry_seq = r.telemetry_seq();
    while (!radio_events.empty() && radio_events.front() <= reached) radio_events.pop_front();
    while (!sensor_events.empty() && sensor_events.front() <= reached) sensor_events.pop_front();
  }
};

/// The truth of every millisecond of the last kMillis, for the telemetry join.
class TruthRing {
 public:
  static constexpr Millis kMillis = 1 << 16;  // 65 s: far beyond a node's lag behind the plant
  TruthRing() : slots_(static_cast<std::size_t>(kMillis)) {}
  void record(Millis ms, const std::array<double, kStateSize>& s) { slots_[slot(ms)] = {ms, s}; }
  bool find(Millis ms, std::array<double, kStateSize>& out) const {
    if (ms < 0) return false;
    const Entry& e = slots_[slot(ms)];
    if (e.ms != ms) return false;
    out = e.state;
    return true;
  }

 private:
  struct Entry {
    Millis ms = -1;
    std::array<double, kStateSize> state{};
  };
  static std::size_t slot(Millis ms) { return static_cast<std::size_t>(ms % kMillis); }
  std::vector<Entry> slots_;
};

/// Judges a sphere from its telemetry rows joined with the truth (summary.json): the estimation
/// error at every row once PADS has a fix, the tracking error per test maneuver, the final error
/// when a test ends. sphere_sim samples the same figures every 100 ms in the plant's thread; under
/// HIL the estimate exists only in the rows, so these are taken at the control rate.
struct RowJudge {
  double pos_sq = 0, att_sq = 0;
  std::uint64_t n = 0;
  double est_err_max = 0;
  double far_since = -1;
  bool diverged = false;
  double final_pos = 0, final_att = 0;
  bool in_test = false;
  std::array<double, kStateSize> last_test_target{};
  std::vector<sim::SphereSummary::ManeuverTracking> tracking;
  double track_sum = 0, track_t0 = 0;
  std::uint64_t track_n = 0;

  void add(const exec::TelemetryRecord& r) {
    if (!r.has_truth) return;
    const State t = State::from_array(r.truth);
    const State e = State::from_array(r.estimate);
    if (r.phase != exec::Phase::Off) {
      const double err = (e.position - t.position).norm();
      est_err_max = std::max(est_err_max, err);
      if (err > sim::kDivergedDistance) {
        if (far_since < 0) far_since = r.time;
        if (r.time - far_since > sim::kDivergedSeconds + 1e-9) diverged = true;
      } else {
        far_since = -1;
      }
      if (r.flags & exec::kFlagGlobalFix) {
        pos_sq += err * err;
        const double a = rotation_angle(attitude_error(e.attitude, t.attitude));
        att_sq += a * a;
        ++n;
      }
    }
    const bool test = r.phase == exec::Phase::Test;
    if (in_test && !test) {  // the test just ended: how close to its last target?
      const State target = State::from_array(last_test_target);
      final_pos = (target.position - t.position).norm();
      final_att = rotation_angle(attitude_error(target.attitude, t.attitude)) * 180.0 / kPi;
    }
    in_test = test;
    if (test) {
      last_test_target = r.target;
      if (tracking.empty() || tracking.back().maneuver != r.maneuver || tracking.back().test != r.test) {
        tracking.push_back({r.test, r.maneuver, 0.0, 0.0});
        track_sum = 0;
        track_n = 0;
        track_t0 = r.time;
      }
      const State target = State::from_array(r.target);
      track_sum += (target.position - t.position).norm();
      ++track_n;
      tracking.back().duration_s = r.time - track_t0;
      tracking.back().mean_position_error_m = track_sum / static_cast<double>(track_n);
    }
  }
};

/// One sphere as the plant sees it over the wires: its events out, its commands in.
struct SphereNode final : hal::HardwareListener {
  SphereNode(hil::Participant& p, plant::Plant& plant_, int id_, Doorbell& bell, bool realtime)
      : id(id_),
        plant(plant_),
        imu(p, id),
        ir(p, id),
        tof(p, id),
        radio_rx(p, id),
        grant(p, id),
        truth(p, id),
        valves(p, id, bell),
        ir_flash(p, id, bell),
        radio_tx(p, id, bell),
        report(p, id, bell),
        telemetry(p, id, bell),
        summary(p, id, bell),
        status_in(p, id, bell),
        heartbeat(p, id, realtime ? hil::kHeartbeatLeaseMs : kLockstepLeaseMs) {}

  int id;
  plant::Plant& plant;
  Outbox<hil::Stream::imu> imu;
  Outbox<hil::Stream::ir> ir;
  Outbox<hil::Stream::tof> tof;
  Outbox<hil::Stream::radio_rx> radio_rx;
  Outbox<hil::Stream::grant> grant;
  Outbox<hil::Stream::truth> truth;
  Inbox<hil::Stream::valves, 4096> valves;
  Inbox<hil::Stream::ir_flash, 64> ir_flash;
  Inbox<hil::Stream::radio_tx, 256> radio_tx;
  Inbox<hil::Stream::report, 64> report;
  Inbox<hil::Stream::telemetry, 2048> telemetry;
  Inbox<hil::Stream::summary, 4> summary;
  Inbox<hil::Stream::status, 16> status_in;
  PeerWatch heartbeat;  // the executive's heartbeat: is it still there?
  bool heartbeat_heard = false;  // real time: said once per incarnation (its lapse can be seen from then)

  bool live = false;          // real time: commands act when they arrive, events carry wall_ns
  LatencyHistogram valve_latency;
  bool status_done = false;   // real time: the end condition comes with the status
  bool dead = false;
  bool ready_seen = false;    // real time: a ready report (a node starting, or rejoining) came
  std::vector<std::pair<double, double>> lapses;  // real time: [heartbeat lapsed, back] plant s (back < 0: never)
  NodeSync sync;
  hil::wire::Report pending{};
  bool have_pending = false;
  std::deque<hal::ValveCommand> valve_queue;
  std::deque<std::pair<Millis, hal::RadioPacket>> radio_queue;
  std::deque<Millis> flash_queue;
  std::optional<hil::wire::Summary> final_summary;
  std::uint64_t rejected = 0;
  bool touched_wall = false;
  TruthRing truth_ring;
  RowJudge judge;
  exec::TelemetrySink* sink = nullptr;
  std::chrono::steady_clock::time_point last_flush{};  // of `sink`, by the wall clock
  std::uint32_t telemetry_rows = 0;

  hil::wire::ImuSample w_imu;
  hil::wire::IrEvent w_ir;
  hil::wire::TofFrame w_tof;
  hil::wire::RadioPacket w_radio;

  hil::Stamp stamp() const { return hil::Stamp{static_cast<std::uint8_t>(id), 0, plant.tick()}; }
  void on_imu(const hal::ImuSample& s) override {
    hil::to_wire(s, stamp(), w_imu);
    w_imu.wall_ns(live ? monotonic_ns() : 0);
    imu.write(w_imu);
    sync.sensor_events.push_back(plant.tick());
  }
  void on_ir(const hal::IrEvent& e) override {
    hil::to_wire(e, stamp(), w_ir);
    w_ir.wall_ns(live ? monotonic_ns() : 0);
    ir.write(w_ir);
  }
  void on_tof(const hal::TofFrame& f) override {
    hil::to_wire(f, stamp(), w_tof);
    w_tof.wall_ns(live ? monotonic_ns() : 0);
    tof.write(w_tof);
    sync.sensor_events.push_back(plant.tick());
  }
  void on_radio(const hal::RadioPacket& p) override {
    if (!hil::to_wire(p, stamp(), w_radio)) return;
    w_radio.wall_ns(live ? monotonic_ns() : 0);
    radio_rx.write(w_radio);
    sync.radio_events.push_back(plant.tick());
  }

  bool matched() {
    return imu.writer().matched() && ir.writer().matched() && tof.writer().matched() &&
           radio_rx.writer().matched() && grant.writer().matched() && valves.reader().matched() &&
           ir_flash.reader().matched() && radio_tx.reader().matched() && report.reader().matched() &&
           telemetry.reader().matched() && summary.reader().matched();
  }
  /// The executive's heartbeat (MANUAL_BY_TOPIC, 300 ms lease): false once it was alive and is not.
  bool alive() { return !heartbeat.gone(); }
  void send_grant(Millis until, bool end, std::int64_t epoch_ns = 0) {
    hil::wire::Grant g;
    g.grant_until_ms(until);
    g.epoch_ns(epoch_ns);
    g.wall_ns(live ? monotonic_ns() : 0);
    g.imu_seq(imu.seq());
    g.ir_seq(ir.seq());
    g.tof_seq(tof.seq());
    g.radio_seq(radio_rx.seq());
    g.end_of_run(end);
    grant.write(g);
    sync.granted = until;
  }
  void publish_truth() {
    const plant::BodyState& b = plant.truth(id);
    hil::wire::Truth t;
    t.stamp_ms(plant.tick());
    t.time(plant.time());
    t.state(b.state().to_array());
    t.touched_wall(touched_wall);
    t.valve_open_seconds(plant.thrusters(id).total_valve_open_seconds());
    truth.write(t);
  }

  /// Takes what arrived; `next_apply` is the first ms whose commands are not applied yet.
  void drain(Millis next_apply) {
    // Whether the newest report is complete is decided before the commands are taken: an inbox
    // counts a sample only once it is in the ring, so every command the report counts is then
    // taken below (deciding after would race with a command arriving in between).
    hil::wire::Report rep;
    while (report.pop(rep)) {
      pending = rep;
      have_pending = true;
      if (live && rep.reached_ms() == 0 && !rep.last()) ready_seen = true;
    }
    if (live) have_pending = have_pending && pending.last();  // real time: only the last report counts
    const bool complete = have_pending && valves.last_seq() >= pending.valve_seq() &&
                          ir_flash.last_seq() >= pending.ir_flash_seq() && radio_tx.last_seq() >= pending.radio_seq();
    hil::wire::ValveCommand v;
    while (valves.pop(v)) {
      if (live) {  // real time: the plant applies it at its tick (or the next, if that has passed)
        hal::ValveCommand c;
        if (v.cancel() || !hil::from_wire(v, c)) {
          ++rejected;
          continue;
        }
        if (!dead) plant.hardware(id).set_valves(c);
        continue;
      }
      if (v.at_ms() < next_apply)
        protocol_error("sphere " + std::to_string(id) + " sent a valve command for ms " + std::to_string(v.at_ms()) +
                       ", already flown (at " + std::to_string(next_apply) + ")");
      // A command for at_ms voids every command sent before for at_ms or later (exec_link.hpp).
      while (!valve_queue.empty() && valve_queue.back().at_ms >= v.at_ms()) valve_queue.pop_back();
      if (v.cancel()) continue;
      hal::ValveCommand c;
      if (!hil::from_wire(v, c)) {
        ++rejected;
        continue;
      }
      valve_queue.push_back(c);
    }
    hil::wire::IrFlashRequest f;
    while (ir_flash.pop(f)) {
      if (live) {
        if (!dead) plant.hardware(id).request_ir_flash();
        continue;
      }
      if (f.stamp_ms() < next_apply) protocol_error("sphere " + std::to_string(id) + " asked for an IR flash too late");
      flash_queue.push_back(f.stamp_ms());
    }
    hil::wire::RadioPacket r;
    while (radio_tx.pop(r)) {
      hal::RadioPacket p;
      if (!hil::from_wire(r, p) || p.from != id) {
        ++rejected;
        continue;
      }
      if (live) {
        if (!dead) plant.hardware(id).radio_send(p);
        continue;
      }
      if (r.stamp_ms() < next_apply)
        protocol_error("sphere " + std::to_string(id) + " sent a radio packet for ms " + std::to_string(r.stamp_ms()) +
                       ", already flown (at " + std::to_string(next_apply) + "; its last report: reached " +
                       std::to_string(sync.reached) + ", next " + std::to_string(sync.next) + ")");
      radio_queue.emplace_back(r.stamp_ms(), p);
    }
    if (complete) {
      sync.accept(pending);
      have_pending = false;
    }
    hil::wire::Telemetry t;
    while (telemetry.pop(t)) {
      exec::TelemetryRecord rec;
      if (!from_wire(t, rec) || rec.sphere != id) {
        ++rejected;
        continue;
      }
      rec.has_truth = truth_ring.find(rec.onboard_ms, rec.truth);  // the join, outside flight code
      judge.add(rec);
      ++telemetry_rows;
      if (sink) {
        if (t.opens_test()) sink->begin_test(rec.sphere, rec.test);
        sink->write(rec);
      }
    }
    // The file follows within 0.2 s of wall time, for a viewer that reads it as it grows
    // (sphere_view --follow, sphere_hil run --view).
    if (sink && std::chrono::steady_clock::now() - last_flush > std::chrono::milliseconds(200)) {
      last_flush = std::chrono::steady_clock::now();
      sink->flush();
    }
    hil::wire::Summary s;
    while (summary.pop(s)) final_summary = s;
    hil::wire::Status st;
    while (status_in.pop(st)) status_done = st.done();
  }

  /// The commands of ms `now`, onto the plant's hardware (queued there for the next step).
  void apply(Millis now) {
    hal::Hardware& hw = plant.hardware(id);
    while (!valve_queue.empty() && valve_queue.front().at_ms == now) {
      hw.set_valves(valve_queue.front());
      valve_queue.pop_front();
    }
    while (!radio_queue.empty() && radio_queue.front().first == now) {
      hw.radio_send(radio_queue.front().second);
      radio_queue.pop_front();
    }
    while (!flash_queue.empty() && flash_queue.front() == now) {
      hw.request_ir_flash();
      flash_queue.pop_front();
    }
  }
};

/// The ground (the laptop's radio, sphere_ctl --script): radio both ways, synchronised like a sphere.
struct GroundNode final : hal::HardwareListener {
  GroundNode(hil::Participant& p, plant::Plant& plant_, Doorbell& bell)
      : plant(plant_), radio_rx(p, hil::kGround), grant(p, hil::kGround), radio_tx(p, hil::kGround, bell),
        report(p, hil::kGround, bell) {}
  plant::Plant& plant;
  Outbox<hil::Stream::radio_rx> radio_rx;
  Outbox<hil::Stream::grant> grant;
  Inbox<hil::Stream::radio_tx, 256> radio_tx;
  Inbox<hil::Stream::report, 64> report;
  NodeSync sync;
  bool live = false;
  hil::wire::Report pending{};
  bool have_pending = false;
  std::deque<std::pair<Millis, hal::RadioPacket>> radio_queue;
  std::uint64_t rejected = 0;
  hil::wire::RadioPacket w_radio;

  void on_imu(const hal::ImuSample&) override {}
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame&) override {}
  void on_radio(const hal::RadioPacket& p) override {  // the ground acts on its schedule only: no wake
    if (hil::to_wire(p, hil::Stamp{0, 0, plant.tick()}, w_radio)) radio_rx.write(w_radio);
  }
  bool matched() {
    return radio_rx.writer().matched() && grant.writer().matched() && radio_tx.reader().matched() &&
           report.reader().matched();
  }
  void send_grant(Millis until, bool end, std::int64_t epoch_ns = 0) {
    hil::wire::Grant g;
    g.grant_until_ms(until);
    g.epoch_ns(epoch_ns);
    g.radio_seq(radio_rx.seq());
    g.end_of_run(end);
    grant.write(g);
    sync.granted = until;
  }
  void drain(Millis next_apply) {
    hil::wire::Report rep;
    while (report.pop(rep)) {
      pending = rep;
      have_pending = true;
    }
    const bool complete = have_pending && radio_tx.last_seq() >= pending.radio_seq();  // as SphereNode::drain
    hil::wire::RadioPacket r;
    while (radio_tx.pop(r)) {
      hal::RadioPacket p;
      if (!hil::from_wire(r, p) || p.from != 0) {
        ++rejected;
        continue;
      }
      if (live) {
        plant.ground_send(p);
        continue;
      }
      if (r.stamp_ms() < next_apply) protocol_error("the ground sent a radio packet too late");
      radio_queue.emplace_back(r.stamp_ms(), p);
    }
    if (complete) {
      sync.accept(pending);
      have_pending = false;
    }
  }
  void apply(Millis now) {  // in-process: the ground station sends right after the step to `now`
    while (!radio_queue.empty() && radio_queue.front().first == now) {
      plant.ground_send(radio_queue.front().second);
      radio_queue.pop_front();
    }
  }
};

sim::TaskTiming timing_of(const char* name, const hil::wire::TaskFigures& f) {
  sim::TaskTiming t;
  t.task = name;
  t.jobs = f.jobs();
  t.run_measured = f.run_measured();
  t.overruns = f.overruns();
  t.skipped_periods = f.skipped_periods();
  t.late_1ms_pct = f.late_1ms_pct();
  t.p50_us = f.p50_us();
  t.p99_us = f.p99_us();
  t.p999_us = f.p999_us();
  t.max_us = f.max_us();
  t.run_min_us = f.run_min_us();
  t.run_avg_us = f.run_avg_us();
  t.run_max_us = f.run_max_us();
  return t;
}

}  // namespace

sim::SimSummary run_plant(hil::Participant& participant, const PlantNodeOptions& opt) {
  const config::Node root = config::Node::load_file(opt.table);
  // The whole table is checked here, the flight side too: a table its executives would refuse
  // starts nothing (they would never join, and the plant would wait for them).
  const exec::FlightSoftware flight(root);
  plant::PlantScenario scenario = plant::parse_plant_scenario(root);
  if (opt.seed) scenario.seed = *opt.seed;
  const sim::RunLimits limits = sim::read_run_limits(root);
  plant::Plant plant(scenario);

  // Truth logs (record_dir): the plant's state every 10 ms per sphere. Their headers name the
  // nominal side as the flight software reads it (FlightSoftware: vehicle, test bed, PADS).
  std::vector<std::unique_ptr<exec::TruthRecorder>> truth_logs;  // index = sphere index
  if (!opt.record_dir.empty()) {
    std::filesystem::create_directories(opt.record_dir);
    const auto policy = opt.realtime ? exec::RecordPolicy::Realtime : exec::RecordPolicy::Lossless;
    for (const plant::SphereSetup& s : scenario.spheres)
      truth_logs.push_back(std::make_unique<exec::TruthRecorder>(
          exec::raw_log_path(opt.record_dir, s.id, true),
          record::session_header(sim::session_info(flight, scenario, s, opt.table, "truth", "sphere_plant")), policy));
  }

  Doorbell bell;
  std::vector<std::unique_ptr<SphereNode>> spheres;
  for (const plant::SphereSetup& s : scenario.spheres) {
    spheres.push_back(std::make_unique<SphereNode>(participant, plant, s.id, bell, opt.realtime));
    plant.hardware(s.id).set_listener(spheres.back().get());
  }
  GroundNode ground(participant, plant, bell);
  plant.set_ground_listener(&ground);
  // Real time: commands act when they arrive, from the first (a panel may type before the start).
  for (auto& s : spheres) s->live = opt.realtime;
  ground.live = opt.realtime;

  std::vector<std::unique_ptr<exec::CsvSink>> csv;
  std::unique_ptr<util::RunDirectory> out_folder;  // locked for the run; an earlier run's files removed
  if (!opt.out_dir.empty()) {
    out_folder = std::make_unique<util::RunDirectory>(opt.out_dir, util::RunDirectory::Reuse::ReplaceOurs);
    for (auto& s : spheres) {
      csv.push_back(std::make_unique<exec::CsvSink>(opt.out_dir));
      s->sink = csv.back().get();
    }
  }

  auto stopping = [&] { return opt.stop && opt.stop->load(); };
  // Every node's endpoints matched both ways, then its first report (ms 0).
  const auto wall_start_wait = std::chrono::steady_clock::now();
  auto waited_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_wait).count();
  };
  for (;;) {
    bool all = ground.matched();
    for (auto& s : spheres) all = all && s->matched();
    if (all) break;
    if (stopping()) throw std::runtime_error("stopped before the run started");
    if (waited_s() > opt.wait_peers_s) {
      std::string missing;
      for (auto& s : spheres)
        if (!s->matched()) missing += " sphere_exec --sphere " + std::to_string(s->id) + ",";
      if (!ground.matched()) missing += " sphere_ctl --script,";
      throw std::runtime_error("these nodes did not join within " + std::to_string(static_cast<int>(opt.wait_peers_s)) +
                               " s:" + missing.substr(0, missing.size() - 1));
    }
    bell.wait_for(std::chrono::milliseconds(20));
  }

  const Millis limit_ms = static_cast<Millis>(std::llround(limits.duration_limit * 1000.0));
  Millis done_at = -1;
  const auto wall0 = std::chrono::steady_clock::now();
  auto last_progress = wall0;
  auto last_answer = wall0;

  // Wait for the first report of every node (their ms-0 report says next_ms = 1 at least).
  std::vector<bool> got_first(spheres.size() + 1, false);
  for (;;) {
    bool all = true;
    for (std::size_t i = 0; i < spheres.size(); ++i) {
      spheres[i]->drain(1);
      got_first[i] = got_first[i] || spheres[i]->report.last_seq() > 0;
      all = all && got_first[i] && !spheres[i]->have_pending;
    }
    ground.drain(1);
    got_first.back() = got_first.back() || ground.report.last_seq() > 0;
    all = all && got_first.back() && !ground.have_pending;
    if (all) break;
    if (stopping()) throw std::runtime_error("stopped before the run started");
    if (waited_s() > opt.wait_peers_s) {
      std::string who;
      for (std::size_t i = 0; i < spheres.size(); ++i)
        if (!got_first[i] || spheres[i]->have_pending)
          who += " sphere " + std::to_string(spheres[i]->id) + (got_first[i] ? " (report incomplete)" : "");
      if (!got_first.back() || ground.have_pending) who += " ground";
      throw std::runtime_error("these nodes joined but did not report within " +
                               std::to_string(static_cast<int>(opt.wait_peers_s)) + " s:" + who);
    }
    bell.wait_for(std::chrono::milliseconds(20));
  }

  // After each step: the truth for the telemetry join, and the judge's wall test (true shell
  // within 1 mm of a wall), as sphere_sim does every millisecond.
  auto after_step = [&](Millis now) {
    for (std::size_t i = 0; i < spheres.size(); ++i) {
      const State t = plant.truth(spheres[i]->id).state();
      spheres[i]->truth_ring.record(now, t.to_array());
      if (!truth_logs.empty() && now % sim::kTruthPeriodMs == 0) truth_logs[i]->record({now * 1000, t.to_array()});
      if (!scenario.testbed.inside(t.position, 0.5 * scenario.spheres[i].vehicle.shell_diameter + 1e-3))
        spheres[i]->touched_wall = true;
    }
  };
  std::uint64_t stops = 0;
  Millis last_stop = -1;
  auto progress = [&](Millis now, const char* mode) {
    if (!opt.progress) return;
    const auto w = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(w - last_progress).count() < 0.5) return;
    last_progress = w;
    const double wall = std::chrono::duration<double>(w - wall0).count();
    std::fprintf(stderr, "\rt = %lld s, %ldx (%s, %llu stops)   ", static_cast<long long>(now / 1000),
                 static_cast<long>(static_cast<double>(now) / 1000.0 / std::max(wall, 1e-9)), mode,
                 static_cast<unsigned long long>(stops));
    std::fflush(stderr);
  };
  // The in-process lockstep's end conditions at ms `now`, with every sphere's done flag as of now.
  auto end_reached = [&](Millis now, bool all_done) {
    if (stopping() || now >= limit_ms) return true;
    if (done_at < 0 && all_done) done_at = now;
    return done_at >= 0 && now >= done_at + 1000;
  };
  Millis P = plant.tick();
  // The heartbeat carries the plant's tick: the nodes see the plant vanish, and in lockstep tell a
  // plant that has flown on without needing them (the ground between two script events) from one
  // that stopped making progress.
  std::atomic<std::int64_t> heartbeat_ms{P};
  HeartbeatThread plant_heartbeat(participant, hil::kPlant, &heartbeat_ms);
  bool fifo_granted = false;
  std::string lost;  // a node that died mid-run (its heartbeat lease expired)

  if (opt.realtime) {
    // Real time: tick k at epoch + k ms + 0.5 ms (the nodes' tasks run on the whole ms), catching
    // up after a stall; commands act as they arrive; a sphere whose heartbeat lapses gets its
    // valves closed (the watchdog of a real propulsion board) until it is back.
    for (auto& s : spheres) {
      s->valves.set_latency(&s->valve_latency);  // timed on arrival, not when the tick takes it
      // A restarted executive's writers count from 1 again: a new incarnation, not repeats.
      s->valves.allow_restart(true);
      s->ir_flash.allow_restart(true);
      s->radio_tx.allow_restart(true);
      s->report.allow_restart(true);
      s->telemetry.allow_restart(true);
      s->summary.allow_restart(true);
      s->status_in.allow_restart(true);
      s->ready_seen = false;
    }
    // A ground that joins again (a panel restarted, a ground station per command) counts from 1.
    ground.radio_tx.allow_restart(true);
    ground.report.allow_restart(true);
    const std::int64_t epoch = monotonic_ns() + 300000000LL;  // everyone ready to start on it
    for (auto& s : spheres) s->send_grant(0, false, epoch);
    ground.send_grant(0, false, epoch);
    fifo_granted = set_plant_priority();
    constexpr std::int64_t kPhaseNs = 500000;
    std::int64_t next_ns = epoch + kPhaseNs;
    for (;;) {
      sleep_until_ns(next_ns);
      next_ns += 1000000LL;
      bool end = false;
      while (!end && (P * 1000000LL) + kPhaseNs <= monotonic_ns() - epoch) {
        bool all_done = true;
        for (auto& s : spheres) {
          s->drain(P);
          if (s->ready_seen) {
            // A (re)started executive says it is ready: give it the epoch; it rejoins powered off.
            s->ready_seen = false;
            s->send_grant(0, false, epoch);
            s->heartbeat_heard = false;
            if (s->dead) {
              s->dead = false;
              s->heartbeat.reset();
              if (!s->lapses.empty()) s->lapses.back().second = plant.time();
              std::fprintf(stderr, "sphere_plant: sphere %d is back at t = %.3f s\n", s->id, plant.time());
            }
          }
          if (!s->heartbeat_heard && s->heartbeat.alive()) {
            // From here its watchdog can see it go (the log of a session says whether it could).
            s->heartbeat_heard = true;
            std::fprintf(stderr, "sphere_plant: sphere %d's heartbeat heard at t = %.3f s\n", s->id, plant.time());
          }
          if (!s->dead && !s->alive()) {
            s->dead = true;
            s->lapses.emplace_back(plant.time(), -1.0);
            plant.hardware(s->id).set_valves(hal::ValveCommand{P, 0});
            std::fprintf(stderr, "sphere_plant: sphere %d's heartbeat lapsed at t = %.3f s: valves closed\n", s->id,
                         plant.time());
            if (lost.empty()) lost = "sphere " + std::to_string(s->id) + "'s executive vanished at t = " +
                                     std::to_string(plant.time()) + " s";
            hilnode::exit_on_teardown_failure("sphere_plant", hilnode::kExitNotFinished);  // a lost sphere: exit 1
          }
          all_done = all_done && s->status_done;
        }
        ground.drain(P);
        end = end_reached(P, all_done);
        if (end) break;
        plant.step();
        P = plant.tick();
        heartbeat_ms.store(P, std::memory_order_relaxed);
        after_step(P);
      }
      progress(P, "hil real time");
      if (end) break;
    }
    restore_normal_priority();
  } else {
  // A node whose heartbeat lapsed will never report again, whether or not the plant is waiting
  // for it now (one whose commands are known far ahead is flown without it until then, and at
  // the end every node's last report is awaited): end the run now, not after the node timeout.
  // Checked while the plant waits and at most every 50 ms of flight, so the clock is read rarely.
  auto last_check = std::chrono::steady_clock::now();
  auto lockstep_lost = [&] {
    last_check = std::chrono::steady_clock::now();
    for (auto& s : spheres)
      if (!s->alive() && lost.empty()) {
        lost = "sphere " + std::to_string(s->id) + "'s executive vanished (heartbeat lost) at t = " + std::to_string(P) +
               " ms";
        std::fprintf(stderr, "sphere_plant: %s: the lockstep cannot go on\n", lost.c_str());
        hilnode::exit_on_teardown_failure("sphere_plant", hilnode::kExitNotFinished);
      }
    return !lost.empty();
  };
  for (;;) {
    for (auto& s : spheres) s->drain(P);
    ground.drain(P);
    // Who cannot be stepped past yet?
    bool blocked = false;
    for (auto& s : spheres)
      if (s->sync.reached < P && s->sync.known_until() <= P) {
        blocked = true;
        if (s->sync.granted < P) {
          s->publish_truth();
          s->send_grant(P, false);
        }
      }
    if (ground.sync.reached < P && ground.sync.known_until() <= P) {
      blocked = true;
      if (ground.sync.granted < P) ground.send_grant(P, false);
    }
    if (blocked) {
      if (P != last_stop) ++stops;  // a distinct millisecond at which the plant had to wait
      last_stop = P;
      if (lockstep_lost()) break;
      if (!bell.wait_for(std::chrono::milliseconds(100))) {
        const double quiet = std::chrono::duration<double>(std::chrono::steady_clock::now() - last_answer).count();
        if (stopping()) break;
        if (quiet > opt.node_timeout_s) {
          std::string who;
          for (auto& s : spheres)
            if (s->sync.reached < P && s->sync.known_until() <= P) who += " sphere " + std::to_string(s->id);
          if (ground.sync.reached < P && ground.sync.known_until() <= P) who += " ground";
          throw std::runtime_error("no report for " + std::to_string(static_cast<int>(quiet)) + " s at t = " +
                                   std::to_string(P) + " ms from:" + who + " (process gone?)");
        }
      } else {
        last_answer = std::chrono::steady_clock::now();
      }
      continue;
    }
    last_answer = std::chrono::steady_clock::now();
    if (last_answer - last_check > std::chrono::milliseconds(50) && lockstep_lost()) break;
    // Everyone is known up to P: the in-process lockstep's end conditions, then step.
    bool all_done = true;
    for (auto& s : spheres) all_done = all_done && s->sync.done;
    if (end_reached(P, all_done)) break;
    ground.apply(P);
    for (auto& s : spheres) s->apply(P);
    plant.step();
    P = plant.tick();
    heartbeat_ms.store(P, std::memory_order_relaxed);
    after_step(P);
    progress(P, "hil lockstep");
  }
  }
  const auto wall1 = std::chrono::steady_clock::now();
  if (opt.progress) std::fprintf(stderr, "\n");

  // The end: every node runs up to P, flushes, and sends its last report and summary.
  for (auto& s : spheres) {
    s->publish_truth();
    s->send_grant(P, true);
  }
  ground.send_grant(P, true);
  const auto end_wait = std::chrono::steady_clock::now();
  for (;;) {
    for (auto& s : spheres) s->drain(P + 1);
    ground.drain(P + 1);
    bool all = ground.sync.last;
    for (auto& s : spheres) {
      const bool finished =
          s->sync.last && s->final_summary && s->telemetry.last_seq() >= s->sync.telemetry_seq && s->telemetry.empty();
      // In lockstep a node that vanished before its last words sends none (real time marks it dead).
      if (!opt.realtime && !finished && lost.empty() && !s->alive()) {
        lost = "sphere " + std::to_string(s->id) + "'s executive vanished (heartbeat lost) at the end of the run";
        std::fprintf(stderr, "sphere_plant: %s\n", lost.c_str());
      }
      all = all && (s->dead || finished);
    }
    if (all) break;
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - end_wait).count();
    // Stopped, or a node is gone: the others were told and may be gone too; keep what came.
    if ((stopping() || !lost.empty()) && waited > 1.0) break;
    if (waited > opt.node_timeout_s)
      throw std::runtime_error("the nodes did not finish within " + std::to_string(static_cast<int>(opt.node_timeout_s)) +
                               " s of the end of the run");
    bell.wait_for(std::chrono::milliseconds(20));
  }
  for (auto& c : csv) c->close();

  sim::SimSummary out;
  out.seed = scenario.seed;
  out.scheduler = opt.realtime ? "hil-realtime" : "hil-lockstep";
  if (opt.realtime && !fifo_granted)
    out.realtime_notice = "SCHED_FIFO not permitted for the plant: it ticked at normal priority";
  out.sim_seconds = plant.time();
  out.wall_seconds = std::chrono::duration<double>(wall1 - wall0).count();
  out.speedup = out.sim_seconds / std::max(out.wall_seconds, 1e-9);
  out.target_tolerance = limits.target_tolerance;
  for (auto& c : csv) out.telemetry_files.insert(out.telemetry_files.end(), c->files().begin(), c->files().end());
  for (auto& sp : spheres) {
    const hil::wire::Summary f = sp->final_summary.value_or(hil::wire::Summary{});  // none when stopped
    const RowJudge& j = sp->judge;
    sim::SphereSummary s;
    s.id = sp->id;
    s.tests_expected = f.tests_expected();
    s.tests_completed = f.tests_completed();
    s.maneuvers_run = f.maneuvers_run();
    s.final_position_error_m = j.final_pos;
    s.final_attitude_error_deg = j.final_att;
    s.estimation_position_rms_m = j.n ? std::sqrt(j.pos_sq / static_cast<double>(j.n)) : 0.0;
    s.estimation_attitude_rms_deg = j.n ? std::sqrt(j.att_sq / static_cast<double>(j.n)) * 180.0 / kPi : 0.0;
    s.propellant_thruster_seconds = plant.thrusters(sp->id).total_valve_open_seconds();
    s.propellant_used_kg = plant.thrusters(sp->id).propellant_used();
    s.tank_empty_at_s = plant.thrusters(sp->id).empty_at();
    s.left_volume = sp->touched_wall;
    s.volume_rule_tripped = f.volume_rule_tripped();
    s.estimator_diverged = j.diverged;
    s.estimation_error_max_m = j.est_err_max;
    s.reacquisitions = f.reacquisitions();
    s.gyro_saturated_samples = f.gyro_saturated_samples();
    s.fault_residual_peak = f.fault_residual_peak();
    s.lost_control_jobs = f.lost_control_jobs();
    s.clock_jumps = f.clock_jumps();
    s.clock_correction_s = static_cast<double>(f.clock_correction_us()) * 1e-6;
    s.clock_rejected = f.clock_rejected();
    if (f.thruster_fault() != 0) {  // as sphere_sim's summary (apps/sim/simulation.cpp)
      s.thruster_fault = f.thruster_fault();
      s.thruster_fault_kind = exec::thruster_fault_name(f.thruster_fault_kind() == 1 ? exec::ThrusterFaultKind::StuckOpen
                                                                                      : exec::ThrusterFaultKind::StuckClosed);
      s.thruster_fault_at_s = static_cast<double>(f.thruster_fault_detected_us()) * 1e-6;
    }
    s.velocity_nulled = f.velocity_nulled();
    s.telemetry_dropped = f.telemetry_dropped();
    s.tracking = j.tracking;
    s.valves = sim::valve_figures(plant.valve_timing(sp->id));
    if (sp->final_summary) {
      s.major_faults_after_start = f.major_faults_after_start();
      s.allocations_after_start = f.allocations_after_start();
    }
    for (int k = 0; k < exec::kTaskCount; ++k)
      s.timing.push_back(timing_of(exec::task_name(static_cast<exec::TaskId>(k)), f.tasks()[static_cast<std::size_t>(k)]));
    out.spheres.push_back(s);
    if (f.promise_violations() != 0)
      std::fprintf(stderr, "sphere_plant: sphere %d revised %llu foreseen valve commands after wake events\n", sp->id,
                   static_cast<unsigned long long>(f.promise_violations()));
  }
  // The wires' figures (summary.json "hil"): lockstep stops; in real time the latencies.
  nlohmann::json hil = {{"transport", opt.transport}, {"stops", stops}};
  for (auto& sp : spheres) {
    const std::uint64_t by_plant = sp->rejected + sp->valves.rejected() + sp->ir_flash.rejected() +
                                   sp->radio_tx.rejected() + sp->report.rejected() + sp->telemetry.rejected() +
                                   sp->summary.rejected() + sp->status_in.rejected();
    nlohmann::json h = {{"id", sp->id}, {"samples_rejected_by_plant", by_plant}};
    if (opt.realtime) {  // each time its heartbeat lapsed (valves closed then) and when it was back
      h["executive_lapses"] = nlohmann::json::array();
      for (const auto& [at, back] : sp->lapses)
        h["executive_lapses"].push_back({{"lapsed_at_s", at}, {"back_at_s", back >= 0.0 ? nlohmann::json(back) : nlohmann::json()}});
    }
    if (sp->final_summary) {
      const hil::wire::Summary& f = *sp->final_summary;
      h["samples_rejected_by_exec"] = f.samples_rejected();
      h["valve_revisions"] = f.promise_violations();
      if (opt.realtime)
        h["event_latency_us"] = {{"samples", f.event_latency_samples()}, {"p50", f.event_latency_p50_us()},
                                 {"p99", f.event_latency_p99_us()}, {"max", f.event_latency_max_us()}};
    }
    if (opt.realtime)
      h["valve_latency_us"] = {{"samples", sp->valve_latency.count()}, {"p50", sp->valve_latency.percentile_us(50)},
                               {"p99", sp->valve_latency.percentile_us(99)}, {"max", sp->valve_latency.max_us()}};
    hil["spheres"].push_back(h);
  }
  out.extra["hil"] = hil;
  std::string log_error;  // reported after summary.json is written
  for (auto& t : truth_logs) {
    try {
      out.raw_logs.push_back(t->stop());
    } catch (const std::exception& e) {
      if (log_error.empty()) log_error = e.what();
    }
  }
  sim::judge(out);
  if (!lost.empty()) {
    out.failures.push_back(lost);
    out.exit_code = 1;
  }
  if (stopping()) {
    out.completed = false;
    out.failures.push_back("stopped by a signal");
    out.exit_code = 1;
  }
  if (!opt.out_dir.empty()) sim::write_summary(opt.out_dir + "/summary.json", out);  // whole or not at all, checked
  // All is written: the endpoints' and the participant's teardown (from here on) is bounded.
  const int code = !log_error.empty() ? kExitBadInput : stop_signal() != 0 ? 128 + stop_signal() : out.exit_code;
  bound_teardown("sphere_plant", code, kTeardownSeconds);
  if (!log_error.empty()) throw std::runtime_error(log_error);
  return out;
}

}  // namespace spheres::hilnode
