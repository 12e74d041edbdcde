// sphere_exec: one sphere's flight software in its own process, flying against sphere_plant over
// DDS (docs/DESIGN.md §7). The same Vehicle, tasks and scheduler as sphere_sim; only the hardware
// differs (exec_link.hpp). Links no plant code (the dependency_rule CTest checks).
//   sphere_exec TABLE --sphere N [--realtime] [--domain D] [--transport shm|udp] [--wait-peers S]
//               [--record DIR [--air-temperature C] [--seed N]]
// With --record the vehicle flies on an exec::SessionRecorder around the DDS hardware: the raw
// session log DIR/sphereN.rawlog (src/core/RAWLOG.md) gets every IMU sample, IR event, ToF frame
// and valve command with onboard time stamps.
// Exit codes: 0 the run ended (the plant said so), 1 the plant vanished or the wires failed,
// 2 bad input (one line naming file, line and key), 130/143 stopped by SIGINT/SIGTERM.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <optional>
#include <thread>

#include <fmt/core.h>

#include "exec_link.hpp"
#include "heartbeat.hpp"
#include "realtime_link.hpp"
#include "inbox.hpp"
#include "node_options.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/executive/flight_software.hpp"
#include "spheres/executive/lockstep_scheduler.hpp"
#include "spheres/executive/realtime_scheduler.hpp"
#include "spheres/executive/sci_program.hpp"
#include "spheres/executive/session_recorder.hpp"
#include "spheres/executive/vehicle.hpp"
#include "telemetry_wire.hpp"

namespace {

using namespace spheres;

hil::wire::TaskFigures figures(const exec::TimingStats& t) {
  hil::wire::TaskFigures f;
  f.jobs(t.samples());
  f.run_measured(t.run_samples());
  f.overruns(t.overruns());
  f.skipped_periods(t.skipped_periods());
  f.late_1ms_pct(t.late_percent(1000.0));
  f.p50_us(t.lateness_percentile_us(50));
  f.p99_us(t.lateness_percentile_us(99));
  f.p999_us(t.lateness_percentile_us(99.9));
  f.max_us(t.lateness_max_us());
  f.run_min_us(t.run_min_us());
  f.run_avg_us(t.run_avg_us());
  f.run_max_us(t.run_max_us());
  return f;
}

/// Every 50 ms: the vehicle's status line for sphere_ctl and, in real time, the plant's end
/// condition; sys.fAlive (B.2.3) from the other nodes' heartbeats.
class StatusPublisher {
 public:
  StatusPublisher(hil::Participant& p, int sphere, const exec::Vehicle& v, int expected, std::uint8_t peers)
      : out_(p, sphere), vehicle_(v), expected_(expected) {
    for (int k = 1; k <= hal::kMaxSpheres; ++k)
      if (k != sphere && (peers & (1U << k))) peers_[static_cast<std::size_t>(k)] = std::make_unique<hilnode::PeerWatch>(p, k);
    thread_ = std::thread([this] { loop(); });
  }
  ~StatusPublisher() {
    running_.store(false);
    thread_.join();
  }
  bool done() const {
    const exec::VehicleStatus s = vehicle_.status();
    return s.tests_completed >= expected_ && s.phase != exec::Phase::Test && s.phase != exec::Phase::NullingVelocity;
  }
  std::uint8_t alive_mask() const { return alive_.load(); }

 private:
  void loop() {
    hil::wire::Status st;
    while (running_.load()) {
      std::uint8_t alive = 0;
      for (int k = 1; k <= hal::kMaxSpheres; ++k)
        if (peers_[static_cast<std::size_t>(k)] && peers_[static_cast<std::size_t>(k)]->alive())
          alive = static_cast<std::uint8_t>(alive | (1U << k));
      alive_.store(alive);
      const exec::VehicleStatus s = vehicle_.status();
      st.phase(static_cast<std::uint8_t>(vehicle_.powered() ? s.phase : exec::Phase::Off));
      st.test(static_cast<std::uint8_t>(s.test));
      st.maneuver(static_cast<std::uint8_t>(s.maneuver));
      st.position_error(s.position_error);
      st.propellant_fraction(-1.0);
      st.battery_fraction(-1.0);
      st.tests_completed(s.tests_completed);
      st.done(done());
      st.alive_mask(alive);
      out_.write(st);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // sys.fAlive within the lease + 50 ms
    }
  }
  hilnode::Outbox<hil::Stream::status> out_;
  const exec::Vehicle& vehicle_;
  int expected_;
  std::array<std::unique_ptr<hilnode::PeerWatch>, hal::kMaxSpheres + 1> peers_{};
  std::atomic<std::uint8_t> alive_{0};
  std::atomic<bool> running_{true};
  std::thread thread_;
};

void fill_summary(hil::wire::Summary& s, exec::Vehicle& vehicle, int expected) {
  const exec::VehicleReport r = vehicle.report();
  s.tests_expected(expected);
  s.tests_completed(r.tests_completed);
  s.maneuvers_run(r.maneuvers_run);
  s.volume_rule_tripped(r.left_volume);
  s.aborted(r.aborted);
  s.velocity_nulled(r.velocity_nulled);
  s.telemetry_dropped(r.telemetry_dropped);
  s.global_updates(r.global_updates);
  s.global_rejected(r.global_rejected);
  s.imu_dropped(r.imu_dropped);
  s.tof_dropped(r.tof_dropped);
  s.reacquisitions(r.reacquisitions);
  s.gyro_saturated_samples(r.gyro_saturated_samples);
  s.fault_residual_peak(r.fault_residual_peak);
  s.lost_control_jobs(r.lost_control_jobs);
  s.clock_jumps(r.clock_jumps);
  s.clock_correction_us(r.clock_correction_us);
  s.clock_rejected(r.clock_rejected);
  if (r.thruster_fault.thruster != 0) {
    s.thruster_fault(static_cast<std::uint8_t>(r.thruster_fault.thruster));
    s.thruster_fault_kind(r.thruster_fault.kind == exec::ThrusterFaultKind::StuckOpen ? 1 : 2);
    s.thruster_fault_detected_us(r.thruster_fault.detected_us);
  }
  for (int k = 0; k < exec::kTaskCount; ++k)
    s.tasks()[static_cast<std::size_t>(k)] = figures(vehicle.timing(static_cast<exec::TaskId>(k)));
}

/// --record and what the raw log's header says that this process cannot know itself.
struct RecordOptions {
  std::string dir;                          ///< empty: no raw log
  std::optional<double> air_temperature_c;  ///< the session thermometer
  std::optional<std::uint64_t> seed;        ///< the plant's seed (sphere_hil passes it)
};

/// The raw session recorder around `hardware`, or none without --record.
std::unique_ptr<exec::SessionRecorder> make_recorder(const exec::FlightSoftware& flight, int sphere,
                                                     const std::string& table, const RecordOptions& rec,
                                                     hal::Hardware& hardware, exec::RecordPolicy policy) {
  if (rec.dir.empty()) return nullptr;
  std::filesystem::create_directories(rec.dir);
  record::SessionInfo info;
  info.kind = "sensors";
  info.sphere = sphere;
  info.seed = rec.seed;
  info.table = table;
  info.vehicle = &flight.vehicle(sphere);
  info.testbed = &flight.testbed();
  info.bias_table = flight.pads().bias_table_source;
  info.pads_global_rate_hz = flight.pads().global_rate;
  info.air_temperature_c = rec.air_temperature_c;
  // No imu_rate_hz: the flight computer knows its IMU's limit, not the rate the unit really samples at.
  info.recorder = "sphere_exec";
  return std::make_unique<exec::SessionRecorder>(hardware, exec::raw_log_path(rec.dir, sphere),
                                                 record::session_header(info), policy);
}

/// After the flight: drains and closes the raw log (a write error throws, naming file and byte).
void finish_recorder(exec::SessionRecorder* recorder, int sphere) {
  if (!recorder) return;
  const exec::RecorderStats r = recorder->stop();
  fmt::print(stderr, "sphere_exec {}: raw log {}: {} records ({} IMU, {} IR, {} ToF, {} valve), {} dropped\n", sphere,
             r.path, r.written, r.imu, r.ir, r.tof, r.valves, r.dropped);
}

/// run_realtime's and run_lockstep's answer when the plant's endpoints did not all match within the join window.
constexpr int kNotJoined = -1;

/// Real time: the RealtimeScheduler on the plant's epoch until the plant ends the run. Waits up to
/// `join` for the plant's endpoints (kNotJoined when they did not match: nothing flew), then up to
/// `peers` for the plant's start.
int run_realtime(const exec::FlightSoftware& flight, int sphere, hil::Participant& participant,
                 const std::atomic<bool>& stop, std::chrono::milliseconds join, std::chrono::milliseconds peers,
                 const std::string& table, const RecordOptions& rec) {
  const int expected = flight.tests_expected(sphere);
  hilnode::RealtimeLink link(participant, sphere);
  std::unique_ptr<exec::SciProgram> program = flight.make_program(sphere);
  // Real time: a full ring drops (counted in the log's End record) rather than stall a flight task.
  const std::unique_ptr<exec::SessionRecorder> recorder =
      make_recorder(flight, sphere, table, rec, link, exec::RecordPolicy::Realtime);
  exec::Vehicle vehicle(flight.setup(sphere), recorder ? static_cast<hal::Hardware&>(*recorder) : link, *program);
  hilnode::TelemetryWriter telemetry(participant, sphere);
  hilnode::Outbox<hil::Stream::summary> summary(participant, sphere);
  vehicle.set_telemetry_sink(&telemetry);
  hilnode::HeartbeatThread heartbeat(participant, sphere);
  StatusPublisher status(participant, sphere, vehicle, expected, flight.plan().participants());
  // Everything is built before the wait, which then overlaps the matching (a rejoin must be quick).
  if (!link.wait_plant(join) || !telemetry.writer().wait_matched(1, join) || !summary.writer().wait_matched(1, join))
    return kNotJoined;
  const std::int64_t epoch = link.wait_start(stop, peers);
  if (epoch == 0) {
    if (stop.load()) return 128 + hilnode::stop_signal();
    return hilnode::bad_environment("sphere_exec " + std::to_string(sphere),
                                    fmt::format("the plant did not start the run within {} s", peers.count() / 1000));
  }
  exec::Wakeup wakeup;
  vehicle.set_pads_wakeup(&wakeup);
  vehicle.set_telemetry_drained_outside(true);  // published from this thread, not a flight task
  exec::RealtimeScheduler scheduler(link, nullptr, {&vehicle}, wakeup);
  scheduler.set_epoch_ns(epoch);
  bool plant_lost = false;
  scheduler.run(1000000000LL, [&] {
    vehicle.drain_telemetry();
    plant_lost = plant_lost || link.plant_gone();
    return link.ended() || stop.load() || plant_lost;
  });
  vehicle.set_pads_wakeup(nullptr);
  if (plant_lost) {
    link.set_valves(hal::ValveCommand{link.now_ms(), 0});  // the propulsion stage's last word: all closed
    fmt::print(stderr, "sphere_exec {}: sphere_plant vanished (heartbeat lapsed) at t = {:.3f} s: valves closed, exiting\n",
               sphere, static_cast<double>(link.now_ms()) * 1e-3);
    hilnode::exit_on_teardown_failure("sphere_exec " + std::to_string(sphere), 1);
    return 1;
  }
  if (!scheduler.report().notice.empty()) fmt::print(stderr, "sphere_exec {}: note: {}\n", sphere, scheduler.report().notice);
  if (stop.load()) {
    fmt::print(stderr, "sphere_exec {}: stopped by signal {}; valves closed\n", sphere, hilnode::stop_signal());
    link.set_valves(hal::ValveCommand{link.now_ms(), 0});
    return 128 + hilnode::stop_signal();
  }
  vehicle.flush();
  hil::wire::Summary s;
  s.onboard_ms(link.now_ms());
  fill_summary(s, vehicle, expected);
  s.major_faults_after_start(scheduler.report().major_faults_after_start);
  s.allocations_after_start(scheduler.report().allocations_after_start);
  s.samples_rejected(link.samples_rejected());
  const hilnode::LatencyHistogram& lat = link.event_latency();
  s.event_latency_samples(lat.count());
  s.event_latency_p50_us(lat.percentile_us(50));
  s.event_latency_p99_us(lat.percentile_us(99));
  s.event_latency_max_us(lat.max_us());
  summary.write(s);
  link.final_report(status.done(), telemetry.seq());
  finish_recorder(recorder.get(), sphere);
  link.wait_plant_gone(std::chrono::seconds(10));
  return 0;
}

/// Lockstep: the LockstepScheduler in the plant's windows until it ends the run. Waits up to
/// `join` for the plant's endpoints (kNotJoined when they did not match: nothing flew), then up
/// to `peers` for its recorder.
int run_lockstep(const exec::FlightSoftware& flight, int sphere, hil::Participant& participant,
                 const std::atomic<bool>& stop, std::chrono::milliseconds join, std::chrono::milliseconds peers,
                 double node_timeout, const std::string& table, const RecordOptions& rec) {
  const int expected = flight.tests_expected(sphere);
  hilnode::ExecLink link(participant, sphere);
  std::unique_ptr<exec::SciProgram> program = flight.make_program(sphere);
  // Lockstep: the log loses nothing (a producer waits for the writer; lockstep is not real time).
  const std::unique_ptr<exec::SessionRecorder> recorder =
      make_recorder(flight, sphere, table, rec, link, exec::RecordPolicy::Lossless);
  exec::Vehicle vehicle(flight.setup(sphere), recorder ? static_cast<hal::Hardware&>(*recorder) : link, *program);
  hilnode::TelemetryWriter telemetry(participant, sphere);
  hilnode::Outbox<hil::Stream::summary> summary(participant, sphere);
  vehicle.set_telemetry_sink(&telemetry);
  exec::LockstepScheduler scheduler(link, {&vehicle});
  link.attach(vehicle, scheduler);
  link.set_stop_flag(&stop);
  link.set_progress_timeout(std::chrono::milliseconds(static_cast<long long>(node_timeout * 1000.0)));
  hilnode::HeartbeatThread heartbeat(participant, sphere);

  if (!link.wait_plant(join)) return kNotJoined;
  // The plant records the telemetry: wait for its reader too, so the first rows are not lost.
  if (!telemetry.writer().wait_matched(1, peers) || !summary.writer().wait_matched(1, peers)) {
    return hilnode::bad_environment("sphere_exec " + std::to_string(sphere),
                                    fmt::format("the plant's recorder did not appear within {} s (telemetry {}, summary {})",
                                                static_cast<double>(peers.count()) / 1000.0, telemetry.writer().matched(),
                                                summary.writer().matched()));
  }
  auto done = [&] {
    const exec::VehicleStatus s = vehicle.status();
    return s.tests_completed >= expected && s.phase != exec::Phase::Test && s.phase != exec::Phase::NullingVelocity;
  };
  scheduler.run(std::numeric_limits<hal::Millis>::max(), [&] { return link.window_end(done()); });
  if (stop.load()) {
    fmt::print(stderr, "sphere_exec {}: stopped by signal {}\n", sphere, hilnode::stop_signal());
    return 128 + hilnode::stop_signal();
  }
  vehicle.flush();

  hil::wire::Summary s;
  s.onboard_ms(link.now_ms());
  fill_summary(s, vehicle, expected);
  s.major_faults_after_start(-1);  // lockstep: no real-time threads
  s.allocations_after_start(-1);
  s.promise_violations(link.counters().revisions);
  s.samples_rejected(link.samples_rejected());
  summary.write(s);
  link.final_report(done(), telemetry.seq());
  finish_recorder(recorder.get(), sphere);
  if (!link.wait_plant_gone(std::chrono::seconds(10)))
    fmt::print(stderr, "sphere_exec {}: the plant did not finish within 10 s of the last report\n", sphere);
  return 0;
}

int run(const std::string& table, int sphere, const hilnode::WireOptions& wires, double wait_peers, double node_timeout,
        bool realtime, RecordOptions rec) {
  const std::atomic<bool>& stop = hilnode::install_stop_signals();
  const config::Node root = config::Node::load_file(table);
  if (!rec.seed)  // the table's seed, unless told the plant's (sphere_hil passes --seed)
    if (const auto sim = root.find("simulation"))
      if (const auto seed = sim->find("seed")) rec.seed = static_cast<std::uint64_t>(seed->as_int(0, 2147483647));
  exec::FlightSoftware flight(root);
  if (!flight.plan().sphere(sphere))
    root.at("spheres").fail("sphere " + std::to_string(sphere) + " has no tests in this table");
  const auto peers = std::chrono::milliseconds(static_cast<long long>(wait_peers * 1000.0));
  const hil::ParticipantOptions po = wires.participant("sphere_exec s" + std::to_string(sphere), hil::sphere_identity(sphere));
  // Under DDS Security a participant that has not joined within hilnode::kSecureJoinAttempt gives
  // way to a new one (a new GUID, a fresh handshake; not with --record, whose log file the first
  // attempt already made). Nothing has flown then: the plant starts only once every node's
  // endpoints match.
  using hilnode::kSecureJoinAttempt;
  const auto deadline = std::chrono::steady_clock::now() + peers;
  for (int attempt = 1;; ++attempt) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    // With --record the raw log is made with the first participant: no second attempt.
    const bool last = !wires.secure || !rec.dir.empty() || left <= kSecureJoinAttempt;
    hil::Participant participant(po);
    const auto join = last ? std::max(left, std::chrono::milliseconds(1)) : kSecureJoinAttempt;
    const int rc = realtime ? run_realtime(flight, sphere, participant, stop, join, peers, table, rec)
                            : run_lockstep(flight, sphere, participant, stop, join, peers, node_timeout, table, rec);
    if (rc != kNotJoined) return rc;
    if (stop.load()) return 128 + hilnode::stop_signal();
    if (last)
      return hilnode::bad_environment("sphere_exec " + std::to_string(sphere),
                                      fmt::format("no sphere_plant (with its recorder) on domain {} within {} s",
                                                  wires.domain, wait_peers));
    fmt::print(stderr, "sphere_exec {}: not joined after {} s under DDS Security: starting over with a new participant\n",
               sphere, attempt * kSecureJoinAttempt.count() / 1000.0);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"one sphere's flight executive, flying against sphere_plant over DDS", "sphere_exec"};
  std::string table;
  int sphere = 1;
  double wait_peers = 20.0;
  double node_timeout = 30.0;
  bool realtime = false;
  hilnode::WireOptions wires;
  app.add_option("TABLE", table, "maneuver table (YAML)")->required()->check(CLI::ExistingFile);
  app.add_option("--sphere", sphere, "which sphere of the table this process flies (1-3)")
      ->required()
      ->check(CLI::Range(1, 3));
  app.add_option("--wait-peers", wait_peers, "seconds to wait for sphere_plant at start")->check(CLI::Range(0.1, 3600.0));
  app.add_option("--node-timeout", node_timeout,
                 "lockstep: seconds sphere_plant may make no progress while this node waits before the run counts as hung")
      ->check(CLI::Range(1.0, 3600.0));
  app.add_flag("--realtime", realtime, "real-time scheduler on the plant's clock (the plant runs --realtime too)");
  RecordOptions rec;
  double air_temperature = 0.0;
  long long seed = 0;
  app.add_option("--record", rec.dir, "folder for the raw session log sphereN.rawlog (src/core/RAWLOG.md)");
  auto* air_opt = app.add_option("--air-temperature", air_temperature,
                                 "the session thermometer [deg C], for the raw log's header")
                      ->check(CLI::Range(-50.0, 80.0));
  auto* seed_opt = app.add_option("--seed", seed, "the plant's seed, for the raw log's header")
                       ->check(CLI::Range(0LL, 2147483647LL));
  hilnode::add_wire_options(app, wires);
  if (const auto rc = hilnode::parse_command_line(app, argc, argv)) return *rc;
  if (*air_opt) rec.air_temperature_c = air_temperature;
  if (*seed_opt) rec.seed = static_cast<std::uint64_t>(seed);
  const std::string name = "sphere_exec " + std::to_string(sphere);
  return hilnode::guarded_main(name.c_str(), [&] { return run(table, sphere, wires, wait_peers, node_timeout, realtime, rec); });
}
