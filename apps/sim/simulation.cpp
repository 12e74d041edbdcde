#include "simulation.hpp"

#include "truth_join.hpp"

#include <atomic>
#include <chrono>
#include <thread>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "spheres/config/documents.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/estimation/pads_config.hpp"
#include "spheres/executive/flight_software.hpp"
#include "spheres/executive/ground_station.hpp"
#include "spheres/executive/lockstep_scheduler.hpp"
#include "spheres/executive/realtime_scheduler.hpp"
#include "spheres/executive/sci_program.hpp"
#include "spheres/executive/telemetry_writer.hpp"
#include "spheres/plant/plant.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plan_checks.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/registry.hpp"
#include "spheres/util/output_file.hpp"
#include "spheres/math/constants.hpp"

namespace spheres::sim {
namespace {

constexpr double kDefaultDurationLimit = 600.0;  // [s] when simulation.duration_limit is absent

std::string fmt_s(double seconds) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f s", seconds);
  return buf;
}

std::string fmt_m(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f m", metres);
  return buf;
}

}  // namespace

struct Simulation::Impl final : hal::SteppedHardware, exec::GroundLink {
  SimOptions opt;
  // The flight side of the table (plan, plugins, registry, PADS, nominal models) outlives every
  // module instance and Vehicle built from it; the plant reads its own side.
  std::unique_ptr<exec::FlightSoftware> flight;
  plant::PlantScenario scenario;
  double duration_limit = kDefaultDurationLimit;
  double target_tolerance = kDefaultTargetTolerance;
  std::unique_ptr<plant::Plant> plant;
  // Raw session logs (record_dir): they outlive the vehicles built on them, the plant outlives them.
  std::vector<std::unique_ptr<exec::SessionRecorder>> recorders;
  std::vector<std::unique_ptr<exec::TruthRecorder>> truth_logs;  // index = vehicle index
  std::vector<std::unique_ptr<exec::SciProgram>> programs;
  std::vector<std::unique_ptr<exec::Vehicle>> vehicles;
  std::vector<std::unique_ptr<exec::CsvSink>> csv;
  std::vector<std::unique_ptr<exec::MemorySink>> memory;
  std::vector<std::unique_ptr<exec::ThreadedSink>> writers;  // in front of csv (lockstep); joined before it goes
  std::unique_ptr<TruthHistory> truth;  // joined into telemetry here
  std::vector<std::unique_ptr<TruthJoiningSink>> joined;
  std::vector<std::unique_ptr<exec::DecimatingSink>> decimated;
  std::unique_ptr<exec::GroundStation> ground;
  std::vector<sci::ContractLog> contract_logs;
  std::atomic<bool> stop_requested{false};
  std::atomic<int> stop_signal{0};
  std::unique_ptr<exec::LockstepScheduler> lockstep;  // kept across advance() and run()
  std::unique_ptr<util::RunDirectory> out_folder, record_folder;  // locked while this simulation lives
  std::chrono::steady_clock::time_point wall_start{};
  bool wall_started = false;

  std::vector<exec::VehicleTasks*> tasks() {
    std::vector<exec::VehicleTasks*> t;
    for (auto& v : vehicles) t.push_back(v.get());
    return t;
  }
  exec::LockstepScheduler& lockstep_scheduler() {
    if (!lockstep) {
      lockstep = std::make_unique<exec::LockstepScheduler>(*this, tasks());
      lockstep->set_profile(opt.profile);
      lockstep->set_quiet_spans(opt.quiet_spans && opt.pace <= 0.0);  // paced: every ms meets the wall clock
      for (auto& v : vehicles) v->set_profile(opt.profile);
    }
    return *lockstep;
  }
  void start_wall() {
    if (!wall_started) wall_start = std::chrono::steady_clock::now();
    wall_started = true;
  }

  // Figures gathered while flying (hardware thread).
  struct Stats {
    double pos_sq = 0.0, att_sq = 0.0;
    std::uint64_t n = 0;
    int seen_tests = 0;
    double final_pos = 0.0, final_att = 0.0;
    std::vector<SphereSummary::ManeuverTracking> tracking;  // reserved before flight
    std::uint64_t tracking_dropped = 0;  // maneuvers flown past the reserve, not in `tracking`
    int track_test = -1, track_maneuver = -1;  // the maneuver being tracked
    bool track_listed = false;                 // … has an entry in `tracking`
    double track_sum = 0.0;
    std::uint64_t track_n = 0;
    bool left_volume = false;     // truth within a shell radius of a wall
    int far_samples = 0;          // consecutive 100 ms samples with |estimate − truth| > kDivergedDistance
    bool diverged = false;
    double est_err_max = 0.0;
  };
  std::vector<Stats> stats;
  // Each vehicle's status as last read, and its version: it changes at the control rate, and the
  // harness looks at it every millisecond (SeqLock::version says when to read it again). One cache
  // per reader: in real time step_1ms runs on the plant's thread and done() on the caller's.
  struct StatusCache {
    std::vector<exec::VehicleStatus> status;
    std::vector<std::uint32_t> version;
    void resize(std::size_t n) {
      status.resize(n);
      version.assign(n, UINT32_MAX);  // odd: never a version read, so the first look reads
    }
    const exec::VehicleStatus& get(const exec::Vehicle& v, std::size_t i) {
      if (v.status_version() != version[i]) status[i] = v.status(version[i]);
      return status[i];
    }
  };
  StatusCache step_statuses, done_statuses;
  std::vector<int> expected;

  void step_1ms() override {
    if (opt.profile) {
      const std::int64_t t0 = exec::CpuProfile::now_ns();
      plant->step();
      opt.profile->add(exec::ProfilePart::Plant, exec::CpuProfile::now_ns() - t0);
    } else {
      plant->step();
    }
    ground->tick(plant->time());
    const hal::Millis now = plant->tick();
    for (std::size_t i = 0; i < vehicles.size(); ++i) watch(i, now);
  }

  // Quiet spans (LockstepScheduler::skip_quiet): the plant's (Plant::quiet_ms), bounded by what
  // this harness does in a millisecond — a ground command due, the truth log's and the figures'
  // periods, a test just ended, the end of the run (done(): the second after the last test).
  hal::Millis quiet_ms() const override { return lockstep ? harness_bound(plant->quiet_ms()) : 0; }
  // Busy spans (skip_quiet): the plant's (Plant::busy_ms) within the same bounds. In them the
  // harness still judges the walls each millisecond, where the plant's bound cannot rule a touch out.
  hal::Millis busy_ms() const override { return lockstep ? harness_bound(plant->busy_ms()) : 0; }
  void step_busy(hal::Millis n) override {
    std::int64_t t0 = opt.profile ? exec::CpuProfile::now_ns() : 0;  // each step timed as step_1ms's
    plant->step_busy(n, [&] {
      if (opt.profile) opt.profile->add(exec::ProfilePart::Plant, exec::CpuProfile::now_ns() - t0);
      const hal::Millis now = plant->tick();
      for (std::size_t i = 0; i < vehicles.size(); ++i)
        if (!plant->truth_clear_of_walls(vehicles[i]->sphere_id())) watch(i, now);
      if (opt.profile) t0 = exec::CpuProfile::now_ns();
    });
  }
  // The milliseconds of a span the plant offers (n) that this harness has nothing to do in.
  hal::Millis harness_bound(hal::Millis n) const {
    const hal::Millis now = plant->tick();
    auto before_multiple = [now](hal::Millis period) { return (now / period + 1) * period - now - 1; };
    n = std::min(n, before_multiple(100));
    if (!truth_logs.empty()) n = std::min(n, before_multiple(kTruthPeriodMs));
    const double g = ground->next_due();  // tick(t) sends what is due by t + 1e-9
    if (g < std::numeric_limits<double>::infinity()) {
      hal::Millis m = now + 1;
      while (m <= now + n && !(g <= static_cast<double>(m) * plant::Plant::kStep + 1e-9)) ++m;
      n = std::min(n, m - now - 1);
    }
    if (done_at >= 0) n = std::min(n, done_at + 1000 - now - 1);
    for (std::size_t i = 0; i < vehicles.size() && n > 0; ++i)
      if (vehicles[i]->status_version() != step_statuses.version[i] ||
          step_statuses.status[i].tests_completed != stats[i].seen_tests)
        return 0;  // a status to read first
    return std::max<hal::Millis>(n, 0);
  }
  void step_quiet(hal::Millis n) override {
    auto plant_step = [&](hal::Millis ms) {
      if (!opt.profile) return plant->step_quiet(ms);
      const std::int64_t t0 = exec::CpuProfile::now_ns();
      plant->step_quiet(ms);
      opt.profile->add(exec::ProfilePart::Plant, exec::CpuProfile::now_ns() - t0);
    };
    for (hal::Millis k = 0; k < n;) {
      // The wall test is the only thing the harness may have to do in a quiet millisecond: where
      // every sphere stays in its wall window it has nothing to do, and the plant flies them whole.
      const hal::Millis clear = std::min(n - k, plant->walls_clear_ms());
      if (clear > 0) {
        plant_step(clear);
        k += clear;
        continue;
      }
      plant_step(1);
      ++k;
      const hal::Millis now = plant->tick();
      for (std::size_t i = 0; i < vehicles.size(); ++i)
        if (!plant->truth_clear_of_walls(vehicles[i]->sphere_id())) watch(i, now);
    }
  }

  // What the harness does for vehicle i after the plant's step of millisecond `now`.
  void watch(std::size_t i, hal::Millis now) {
    const int id = vehicles[i]->sphere_id();
    Stats& st = stats[i];
    const exec::VehicleStatus& vs = step_statuses.get(*vehicles[i], i);
    const double wall_margin = 0.5 * scenario.spheres[i].vehicle.shell_diameter + 1e-3;
    // The truth is read where it is used: inside one of the plant's quiet stretches reading it
    // costs an interpolation (world.hpp). The telemetry join needs the millisecond a control job
    // runs in (in lockstep: known here, before the job; in real time: any), the truth log every
    // kTruthPeriodMs, the figures below every 100 ms and at a test's end; the wall test needs it
    // only when the plant's bound on the centre cannot rule a touch out.
    const bool control_now = !lockstep || lockstep->next_control_ms(i) <= now;
    const bool log_now = !truth_logs.empty() && now % kTruthPeriodMs == 0;
    auto far_from_walls = [&] {  // the shell more than 1 mm from every wall, without reading the truth
      if (plant->truth_clear_of_walls(id)) return true;
      double slack = 0.0;
      const Vec3 centre = plant->truth_centre_bound(id, slack);
      return scenario.testbed.inside(centre, wall_margin + slack);
    };
    if (!control_now && !log_now && now % 100 != 0 && vs.tests_completed == st.seen_tests && far_from_walls()) return;
    const State t = plant->truth(id).state();
    truth->record(id, now, t.to_array());
    if (log_now) truth_logs[i]->record({now * 1000, t.to_array()});
    if (vs.tests_completed != st.seen_tests) {  // a test just ended: how close to its target?
      st.seen_tests = vs.tests_completed;
      const State target = State::from_array(vs.last_test_target);
      st.final_pos = (target.position - t.position).norm();
      st.final_att = rotation_angle(attitude_error(target.attitude, t.attitude)) * 180.0 / kPi;
    }
    // Tracking: mean |target − truth| per test maneuver, sampled with the estimation figures.
    if (now % 100 == 0 && vs.phase == exec::Phase::Test) {
      if (vs.maneuver != st.track_maneuver || vs.test != st.track_test) {
        st.track_test = vs.test;
        st.track_maneuver = vs.maneuver;
        // Reserved before flight (no allocation while flying); maneuvers beyond it are counted.
        st.track_listed = st.tracking.size() < st.tracking.capacity();
        if (st.track_listed) st.tracking.push_back({vs.test, vs.maneuver, 0.0, 0.0});
        else ++st.tracking_dropped;
        st.track_sum = 0.0;
        st.track_n = 0;
      }
      const Vec3 target(vs.target_position[0], vs.target_position[1], vs.target_position[2]);
      st.track_sum += (target - t.position).norm();
      ++st.track_n;
      if (st.track_listed) {
        st.tracking.back().duration_s = 0.1 * static_cast<double>(st.track_n);
        st.tracking.back().mean_position_error_m = st.track_sum / static_cast<double>(st.track_n);
      }
    }
    // Judged with the truth: the true shell came within 1 mm of a wall (touched it). The flight
    // rule (4.2.4) acts on the estimate, 1 mm inside the same bound, and may never trip when the
    // estimate is wrong.
    if (!scenario.testbed.inside(t.position, wall_margin)) st.left_volume = true;
    if (now % 100 == 0 && vehicles[i]->powered()) {
      const State e = vehicles[i]->estimate();
      const double err = (e.position - t.position).norm();
      st.est_err_max = std::max(st.est_err_max, err);
      st.far_samples = err > kDivergedDistance ? st.far_samples + 1 : 0;
      if (st.far_samples * 0.1 > kDivergedSeconds + 1e-9) st.diverged = true;
      // Estimation RMS once PADS has its first fix (before it the estimate is the table's init).
      if (vs.acquired) {
        st.pos_sq += err * err;
        const double a = rotation_angle(attitude_error(e.attitude, t.attitude));
        st.att_sq += a * a;
        ++st.n;
      }
    }
  }
  hal::Millis now_ms() const override { return plant->tick(); }
  bool send(const hal::RadioPacket& p) override { return plant->ground_send(p); }

  // Done: every expected test completed and nulled, then one more second so the telemetry
  // shows the vehicles idle with their thrusters off.
  hal::Millis done_at = -1;
  bool done() {
    if (stop_requested.load()) return true;
    if (done_at < 0 && all_tests_done()) done_at = plant->tick();
    return done_at >= 0 && plant->tick() >= done_at + 1000;
  }
  bool all_tests_done() {
    for (std::size_t i = 0; i < vehicles.size(); ++i) {
      const exec::VehicleStatus& vs = done_statuses.get(*vehicles[i], i);
      if (vs.tests_completed < expected[i]) return false;
      if (vs.phase == exec::Phase::Test || vs.phase == exec::Phase::NullingVelocity) return false;
    }
    return true;
  }
};

Simulation::Simulation(const SimOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.opt = options;
  m.truth = std::make_unique<TruthHistory>(options.realtime ? TruthHistory::kRealtimeMillis : TruthHistory::kLockstepMillis);
  const config::Node root = config::Node::load_file(options.table);
  config::apply_overrides(root, options.overrides);
  // The files the table names parse ahead on other threads while the plan is read, each once for
  // the flight software and the plant (config/documents.hpp).
  config::Documents docs;
  exec::FlightSoftware::prefetch(root, docs);
  m.flight = std::make_unique<exec::FlightSoftware>(root, &docs);
  m.scenario = plant::parse_plant_scenario(root, &docs);
  const sci::Plan& plan = m.flight->plan();
  const RunLimits limits = read_run_limits(root);
  m.duration_limit = options.duration_limit.value_or(limits.duration_limit);
  sci::check_ground_script(plan, m.duration_limit);  // a script that begins no test would fly nothing
  m.target_tolerance = limits.target_tolerance;
  if (options.seed) m.scenario.seed = *options.seed;
  if (options.filter) m.flight->pads().filter = *options.filter;

  m.plant = std::make_unique<plant::Plant>(m.scenario);
  const std::uint8_t participants = plan.participants();
  m.ground = std::make_unique<exec::GroundStation>(plan.ground(), m, participants);
  m.plant->set_ground_listener(m.ground.get());

  // The folders first (created, locked, checked or cleared): a bad --out stops here, before anything flies.
  if (!options.out_dir.empty()) m.out_folder = std::make_unique<util::RunDirectory>(options.out_dir, options.out_reuse, "--out");
  if (!options.record_dir.empty()) {
    std::error_code ec;
    const bool same = !options.out_dir.empty() && std::filesystem::equivalent(options.out_dir, options.record_dir, ec);
    if (!same)
      m.record_folder = std::make_unique<util::RunDirectory>(options.record_dir, options.out_reuse, "--record");
  }
  // Lockstep is not real time: its logs lose nothing. Real time drops (and counts) rather than block.
  const exec::RecordPolicy policy = options.realtime ? exec::RecordPolicy::Realtime : exec::RecordPolicy::Lossless;
  m.contract_logs.resize(m.scenario.spheres.size());
  for (std::size_t i = 0; i < m.scenario.spheres.size(); ++i) {
    const plant::SphereSetup& ss = m.scenario.spheres[i];
    if (!plan.sphere(ss.id)) root.at("spheres").fail("sphere " + std::to_string(ss.id) + " has no tests");
    m.programs.push_back(m.flight->make_program(ss.id));
    if (options.validate_contracts) m.programs.back()->set_contract_log(&m.contract_logs[i]);
    const exec::VehicleSetup vs = m.flight->setup(ss.id);
    hal::Hardware* hardware = &m.plant->hardware(ss.id);
    if (!options.record_dir.empty()) {  // the recorder sits between the vehicle and its hardware
      m.recorders.push_back(std::make_unique<exec::SessionRecorder>(
          *hardware, exec::raw_log_path(options.record_dir, ss.id),
          record::session_header(session_info(*m.flight, m.scenario, ss, options.table, "sensors", "sphere_sim")), policy));
      hardware = m.recorders.back().get();
      m.truth_logs.push_back(std::make_unique<exec::TruthRecorder>(
          exec::raw_log_path(options.record_dir, ss.id, true),
          record::session_header(session_info(*m.flight, m.scenario, ss, options.table, "truth", "sphere_sim")), policy));
    }
    m.vehicles.push_back(std::make_unique<exec::Vehicle>(vs, *hardware, *m.programs.back()));
    exec::TelemetrySink* sink = nullptr;
    if (options.memory_telemetry) {
      m.memory.push_back(std::make_unique<exec::MemorySink>());
      sink = m.memory.back().get();
    } else if (!options.out_dir.empty()) {
      m.csv.push_back(std::make_unique<exec::CsvSink>(options.out_dir));
      sink = m.csv.back().get();
      if (!options.realtime) {  // lockstep: rows are formatted and written on a thread of their own
        m.writers.push_back(std::make_unique<exec::ThreadedSink>(*sink));
        sink = m.writers.back().get();
      }
    }
    if (sink) {  // the truth joins the telemetry here, outside flight code
      m.joined.push_back(std::make_unique<TruthJoiningSink>(*m.truth, *sink));
      sink = m.joined.back().get();
      if (options.telemetry_rate_hz) {  // decimated before the join: no work for rows not written
        m.decimated.push_back(std::make_unique<exec::DecimatingSink>(
            std::max<hal::Millis>(1, static_cast<hal::Millis>(std::llround(1000.0 / *options.telemetry_rate_hz))), *sink));
        sink = m.decimated.back().get();
      }
      m.vehicles.back()->set_telemetry_sink(sink);
    }
    m.expected.push_back(m.flight->tests_expected(ss.id));
  }
  m.stats.resize(m.vehicles.size());
  m.step_statuses.resize(m.vehicles.size());
  m.done_statuses.resize(m.vehicles.size());
  for (auto& st : m.stats) st.tracking.reserve(4096);  // no allocation while flying
}

Simulation::~Simulation() = default;

double Simulation::duration_limit() const { return impl_->duration_limit; }
estimation::FilterKind Simulation::pads_filter() const { return impl_->flight->pads().filter; }

double Simulation::telemetry_estimate_bytes() const {
  const Impl& m = *impl_;
  if (m.opt.out_dir.empty()) return 0.0;
  double rows_per_s = 0.0;
  for (const auto& v : m.vehicles) {
    double hz = 1000.0 / static_cast<double>(std::max(1, v->control_period_ms()));
    if (m.opt.telemetry_rate_hz) hz = std::min(hz, *m.opt.telemetry_rate_hz);
    rows_per_s += hz;
  }
  return rows_per_s * m.duration_limit * kTelemetryRowBytes;
}
void Simulation::request_stop(int signal) {
  if (signal != 0) impl_->stop_signal.store(signal);
  impl_->stop_requested.store(true);
}
plant::Plant& Simulation::plant() { return *impl_->plant; }
exec::Vehicle& Simulation::vehicle(int id) {
  for (auto& v : impl_->vehicles)
    if (v->sphere_id() == id) return *v;
  throw std::out_of_range("no sphere " + std::to_string(id));
}
const exec::MemorySink& Simulation::memory(int id) const {
  for (std::size_t i = 0; i < impl_->vehicles.size(); ++i)
    if (impl_->vehicles[i]->sphere_id() == id && i < impl_->memory.size()) return *impl_->memory[i];
  throw std::out_of_range("no memory telemetry for sphere " + std::to_string(id));
}

void Simulation::advance(hal::Millis ms) {
  impl_->start_wall();
  impl_->lockstep_scheduler().run(ms, nullptr);
}

SimSummary Simulation::run() {
  Impl& m = *impl_;
  const std::vector<exec::VehicleTasks*> tasks = m.tasks();
  const auto limit_ms = static_cast<hal::Millis>(std::llround(m.duration_limit * 1000.0)) - m.plant->tick();
  m.start_wall();
  const auto wall0 = m.wall_start;
  auto last_progress = wall0;
  auto progress = [&](hal::Millis now) {
    if (!m.opt.progress) return;
    const auto w = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(w - last_progress).count() < 0.5) return;
    last_progress = w;
    const double wall = std::chrono::duration<double>(w - wall0).count();
    std::string line = "t = " + std::to_string(now / 1000) + " s, " +
                       std::to_string(static_cast<long>(static_cast<double>(now) / 1000.0 / std::max(wall, 1e-9))) + "x |";
    for (auto& v : m.vehicles) {
      const exec::VehicleStatus s = v->status();
      char buf[96];
      std::snprintf(buf, sizeof buf, " sphere %d: test %d maneuver %d err %.3f m |", v->sphere_id(), s.test, s.maneuver,
                    s.position_error);
      line += buf;
    }
    std::fprintf(stderr, "\r%s   ", line.c_str());
    std::fflush(stderr);
  };

  SimSummary out;
  out.seed = m.scenario.seed;
  out.table = std::filesystem::absolute(m.opt.table).lexically_normal().string();
  // An error during the flight (a module that throws, a telemetry file that cannot be written)
  // ends it like a stop: what was written is flushed and closed, the summary says what happened,
  // and the first error is the run's (SimSummary::error). The rest of the teardown goes on after
  // a failure, so one error never hides behind another or leaves a file half-written.
  auto attempt = [&](auto&& step) {
    try {
      step();
    } catch (const std::exception& e) {
      if (out.error.empty()) out.error = config::one_line(e.what());
    } catch (...) {
      if (out.error.empty()) out.error = "stopped by an exception that is not a std::exception";
    }
  };
  if (m.opt.realtime) {
    out.scheduler = "realtime";
    exec::Wakeup wakeup;
    for (auto& v : m.vehicles) {
      v->set_pads_wakeup(&wakeup);
      v->set_telemetry_drained_outside(true);  // this thread writes the files, not a flight task
    }
    exec::RealtimeScheduler rt(m, &m, tasks, wakeup);  // the plant is the hardware's clock
    if (m.opt.job_hook) rt.set_job_hook(m.opt.job_hook);
    rt.set_lateness_trace(m.opt.lateness_trace);
    auto last_flush = std::chrono::steady_clock::now();
    attempt([&] {
      rt.run(limit_ms, [&] {
        for (auto& v : m.vehicles) v->drain_telemetry();
        // This (non-real-time) thread writes the files; they follow the flight within 0.2 s, for
        // a viewer that reads them as they grow (sphere_sim run --realtime --view).
        if (std::chrono::steady_clock::now() - last_flush > std::chrono::milliseconds(200)) {
          last_flush = std::chrono::steady_clock::now();
          for (auto& c : m.csv) c->flush();
        }
        progress(m.plant->tick());
        return m.done();
      });
    });
    for (auto& v : m.vehicles) v->set_pads_wakeup(nullptr);
    out.realtime_notice = rt.report().notice;
    out.realtime = rt.report();
  } else {
    out.scheduler = "lockstep";
    exec::LockstepScheduler& ls = m.lockstep_scheduler();
    const hal::Millis first_tick = m.plant->tick();
    auto last_flush = wall0;
    ls.set_after_tick([&](hal::Millis now) {
      progress(now);
      if (m.opt.pace <= 0.0 || now % 10 != 0) return;
      // Paced: simulated time runs `pace` times the wall clock; the files follow within 0.2 s.
      const auto due = wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(static_cast<double>(now - first_tick) * 1e-3 / m.opt.pace));
      std::this_thread::sleep_until(due);
      if (std::chrono::steady_clock::now() - last_flush > std::chrono::milliseconds(200)) {
        last_flush = std::chrono::steady_clock::now();
        for (auto& w : m.writers) w->flush();
      }
    });
    attempt([&] { ls.run(limit_ms, [&] { return m.done(); }); });
    ls.set_after_tick(nullptr);
    out.quiet_ms = ls.quiet_ms_run();
    out.quiet_spans = ls.quiet_spans_run();
    out.busy_ms = ls.busy_ms_run();
    out.busy_spans = ls.busy_spans_run();
    out.busy_coasted_ms = static_cast<std::int64_t>(m.plant->counters().busy_coasted_steps);
    out.busy_coasts = m.plant->counters().busy_coasts;
  }
  const auto wall1 = std::chrono::steady_clock::now();
  if (m.opt.progress) std::fprintf(stderr, "\n");
  for (auto& v : m.vehicles) attempt([&] { v->flush(); });
  for (auto& w : m.writers) attempt([&] { w->close(); });  // waits for its thread, then closes the file
  for (auto& c : m.csv) {
    attempt([&] { c->close(); });
    out.telemetry_files.insert(out.telemetry_files.end(), c->files().begin(), c->files().end());
  }

  out.sim_seconds = m.plant->time();
  out.wall_seconds = std::chrono::duration<double>(wall1 - wall0).count();
  out.speedup = out.sim_seconds / std::max(out.wall_seconds, 1e-9);
  for (std::size_t i = 0; i < m.vehicles.size(); ++i) {
    exec::Vehicle& v = *m.vehicles[i];
    const exec::VehicleReport r = v.report();
    const Impl::Stats& st = m.stats[i];
    SphereSummary s;
    s.id = v.sphere_id();
    s.tests_expected = m.expected[i];
    s.tests_completed = r.tests_completed;
    s.maneuvers_run = r.maneuvers_run;
    s.final_position_error_m = st.final_pos;
    s.final_attitude_error_deg = st.final_att;
    s.estimation_position_rms_m = st.n ? std::sqrt(st.pos_sq / static_cast<double>(st.n)) : 0.0;
    s.estimation_attitude_rms_deg = st.n ? std::sqrt(st.att_sq / static_cast<double>(st.n)) * 180.0 / kPi : 0.0;
    s.propellant_thruster_seconds = m.plant->thrusters(s.id).total_valve_open_seconds();
    s.propellant_used_kg = m.plant->thrusters(s.id).propellant_used();
    s.tank_empty_at_s = m.plant->thrusters(s.id).empty_at();
    s.left_volume = st.left_volume;
    s.volume_rule_tripped = r.left_volume;
    s.estimator_diverged = st.diverged;
    s.estimation_error_max_m = st.est_err_max;
    s.reacquisitions = r.reacquisitions;
    s.gyro_saturated_samples = r.gyro_saturated_samples;
    s.fault_residual_peak = r.fault_residual_peak;
    s.lost_control_jobs = r.lost_control_jobs;
    s.clock_jumps = r.clock_jumps;
    s.clock_correction_s = static_cast<double>(r.clock_correction_us) * 1e-6;
    s.clock_rejected = r.clock_rejected;
    if (r.thruster_fault.thruster != 0) {
      s.thruster_fault = r.thruster_fault.thruster;
      s.thruster_fault_kind = exec::thruster_fault_name(r.thruster_fault.kind);
      s.thruster_fault_at_s = static_cast<double>(r.thruster_fault.detected_us) * 1e-6;
    }
    s.velocity_nulled = r.velocity_nulled;
    s.telemetry_dropped = r.telemetry_dropped;
    s.valves = valve_figures(m.plant->valve_timing(s.id));
    s.tracking = st.tracking;
    s.tracking_dropped = st.tracking_dropped;
    for (int k = 0; k < exec::kTaskCount; ++k) {
      const exec::TimingStats& t = v.timing(static_cast<exec::TaskId>(k));
      TaskTiming tt;
      tt.task = exec::task_name(static_cast<exec::TaskId>(k));
      tt.jobs = t.samples();
      tt.run_measured = t.run_samples();
      tt.overruns = t.overruns();
      tt.late_1ms_pct = t.late_percent(1000.0);
      tt.skipped_periods = t.skipped_periods();
      tt.p50_us = t.lateness_percentile_us(50);
      tt.p99_us = t.lateness_percentile_us(99);
      tt.p999_us = t.lateness_percentile_us(99.9);
      tt.max_us = t.lateness_max_us();
      tt.run_min_us = t.run_min_us();
      tt.run_avg_us = t.run_avg_us();
      tt.run_max_us = t.run_max_us();
      s.timing.push_back(tt);
    }
    out.spheres.push_back(s);
  }
  out.target_tolerance = m.target_tolerance;
  // The raw logs: drained, trailed and closed now that no flight thread runs; a write error names
  // the file and byte.
  for (std::size_t i = 0; i < m.recorders.size(); ++i) {
    attempt([&] { out.raw_logs.push_back(m.recorders[i]->stop()); });
    attempt([&] { out.raw_logs.push_back(m.truth_logs[i]->stop()); });
  }
  out.interrupted_by_signal = m.stop_signal.load();
  judge(out);
  if (!m.opt.out_dir.empty()) {
    try {
      write_summary(m.opt.out_dir + "/summary.json", out);
    } catch (const std::exception& e) {
      if (out.error.empty()) out.error = config::one_line(e.what());
      else out.error += " (and " + config::one_line(e.what()) + ")";
      out.exit_code = kExitError;
    }
  }
  return out;
}

record::SessionInfo session_info(const exec::FlightSoftware& flight, const plant::PlantScenario& scenario,
                                 const plant::SphereSetup& s, const std::string& table, const std::string& kind,
                                 const std::string& recorder) {
  record::SessionInfo info;
  info.kind = kind;
  info.sphere = s.id;
  info.seed = scenario.seed;
  info.table = table;
  // Sensors: what the flight software knows of its vehicle; truth: the plant's vehicle (the same
  // file, read by the plant with its hardware model).
  info.vehicle = kind == "truth" ? &s.vehicle : &flight.vehicle(s.id);
  info.testbed = &flight.testbed();
  if (kind == "truth") info.true_testbed = &scenario.testbed;
  info.bias_table = flight.pads().bias_table_source;
  info.pads_global_rate_hz = flight.pads().global_rate;
  info.imu_rate_hz = s.hardware.imu_sample_rate;
  info.air_temperature_c = scenario.testbed.temperature;  // the session thermometer: the air as it is
  info.recorder = recorder;
  return info;
}

RunLimits read_run_limits(const config::Node& root) {
  RunLimits l;
  l.duration_limit = kDefaultDurationLimit;
  if (auto sim = root.find("simulation")) {
    if (auto d = sim->find("duration_limit")) l.duration_limit = d->as_double(config::Range{0.0, 1e6, false, true});
    if (auto d = sim->find("target_tolerance")) l.target_tolerance = d->as_double(config::Range{0.0, 10.0, false, true});
  }
  return l;
}

void judge(SimSummary& out) {
  out.completed = out.error.empty();  // the error itself is run.error, printed once as `error:`
  out.failures.clear();
  if (out.interrupted_by_signal != 0) {
    out.completed = false;
    out.failures.push_back(std::string("interrupted by ") + signal_name(out.interrupted_by_signal));
  }
  for (const SphereSummary& s : out.spheres) {
    const std::string who = "sphere " + std::to_string(s.id) + ": ";
    if (s.tests_completed < s.tests_expected) {
      out.completed = false;
      const bool stopped = !out.error.empty() || out.interrupted_by_signal != 0;
      out.failures.push_back(who + std::to_string(s.tests_completed) + " of " + std::to_string(s.tests_expected) +
                             (stopped ? " tests completed before the run was stopped" : " tests completed within the duration limit"));
    }
    if (s.estimator_diverged)
      out.failures.push_back(who + "estimator diverged (|estimate - truth| > 0.1 m for more than 5 s; worst " +
                             fmt_m(s.estimation_error_max_m) + ")");
    if (s.left_volume) out.failures.push_back(who + "left the test volume (true position)");
    if (s.thruster_fault != 0)
      out.failures.push_back(who + "thruster " + std::to_string(s.thruster_fault) + " " + s.thruster_fault_kind +
                             " (detected at t = " + fmt_s(s.thruster_fault_at_s) + "): the test was aborted");
    if (s.tank_empty_at_s >= 0.0 && s.tests_completed < s.tests_expected)
      out.failures.push_back(who + "ran out of propellant at t = " + fmt_s(s.tank_empty_at_s));
    if (s.tests_expected > 0 && s.tests_completed > 0 && s.final_position_error_m > out.target_tolerance)
      out.failures.push_back(who + "ended " + fmt_m(s.final_position_error_m) + " from its target (tolerance " +
                             fmt_m(out.target_tolerance) + ")");
  }
  out.exit_code = out.failures.empty() ? 0 : 1;
  if (out.interrupted_by_signal != 0) out.exit_code = 128 + out.interrupted_by_signal;
  if (!out.error.empty()) out.exit_code = kExitError;
}

ValveFigures valve_figures(const plant::ValveTiming& v) {
  ValveFigures f;
  f.pulses = v.pulses;
  f.timer_closes = v.timer_closes;
  f.on_time_error_p99_ms = v.on_time_error_percentile_ms(99);
  f.overstay_max_ms = static_cast<double>(v.max_overstay_ms);
  return f;
}

std::string signal_name(int signal) {
  if (signal == SIGINT) return "SIGINT";
  if (signal == SIGTERM) return "SIGTERM";
  return "signal " + std::to_string(signal);
}

void write_summary(const std::string& path, const SimSummary& s) {
  util::write_file_atomically(path, to_json(s).dump(2) + "\n");
}

nlohmann::json to_json(const SimSummary& s) {
  nlohmann::json j;
  const bool realtime = s.scheduler == "realtime" || s.scheduler == "hil-realtime";
  j["run"] = {{"sim_seconds", s.sim_seconds}, {"wall_seconds", s.wall_seconds}, {"speedup", s.speedup},
              {"seed", s.seed}, {"scheduler", s.scheduler}, {"completed", s.completed}, {"table", s.table},
              {"timing_clock", realtime ? "monotonic" : "thread_cpu"}, {"target_tolerance_m", s.target_tolerance},
              {"exit_code", s.exit_code}, {"failures", s.failures},
              {"interrupted", s.interrupted_by_signal != 0}};
  if (s.scheduler == "lockstep") j["run"]["quiet_spans"] = {{"ms", s.quiet_ms}, {"spans", s.quiet_spans}, {"busy_ms", s.busy_ms}, {"busy_spans", s.busy_spans},
                                                       {"busy_coasted_ms", s.busy_coasted_ms}, {"busy_coasts", s.busy_coasts}};
  if (s.interrupted_by_signal != 0) j["run"]["interrupt_reason"] = signal_name(s.interrupted_by_signal);
  if (!s.error.empty()) j["run"]["error"] = s.error;
  if (!s.realtime_notice.empty()) j["run"]["notice"] = s.realtime_notice;
  if (s.scheduler == "realtime")
    j["run"]["realtime"] = {{"fifo", s.realtime.fifo}, {"memory_locked", s.realtime.memory_locked},
                            {"major_faults_after_start", s.realtime.major_faults_after_start},
                            {"allocations_after_start", s.realtime.allocations_after_start}};
  j["spheres"] = nlohmann::json::array();
  for (const SphereSummary& x : s.spheres) {
    nlohmann::json t = nlohmann::json::object();
    for (const TaskTiming& tt : x.timing) {
      // Run times: thread CPU time per job in lockstep, wall time per job in real time. Lateness
      // and overruns exist only in real time (virtual time has none): left out in lockstep rather
      // than printed as zeros that look measured.
      t[tt.task] = {{"jobs", tt.jobs}, {"run_measured_jobs", tt.run_measured}, {"run_min_us", tt.run_min_us},
                    {"run_avg_us", tt.run_avg_us}, {"run_max_us", tt.run_max_us}};
      if (realtime) {
        t[tt.task]["overruns"] = tt.overruns;
        t[tt.task]["skipped_periods"] = tt.skipped_periods;
        t[tt.task]["lateness_p50_us"] = tt.p50_us;
        t[tt.task]["lateness_p99_us"] = tt.p99_us;
        t[tt.task]["lateness_p999_us"] = tt.p999_us;
        t[tt.task]["lateness_max_us"] = tt.max_us;
        t[tt.task]["late_1ms_pct"] = tt.late_1ms_pct;
      }
    }
    nlohmann::json tr = nlohmann::json::array();
    for (const auto& m : x.tracking)
      tr.push_back({{"test", m.test}, {"maneuver", m.maneuver}, {"duration_s", m.duration_s},
                    {"mean_position_error_m", m.mean_position_error_m}});
    j["spheres"].push_back({{"id", x.id},
                            {"tests_expected", x.tests_expected},
                            {"tests_completed", x.tests_completed},
                            {"maneuvers_run", x.maneuvers_run},
                            // No test ended: there is no final error (null, not a 0 that looks measured).
                            {"final_position_error_m", x.tests_completed > 0 ? nlohmann::json(x.final_position_error_m) : nlohmann::json()},
                            {"final_attitude_error_deg", x.tests_completed > 0 ? nlohmann::json(x.final_attitude_error_deg) : nlohmann::json()},
                            {"estimation_position_rms_m", x.estimation_position_rms_m},
                            {"estimation_attitude_rms_deg", x.estimation_attitude_rms_deg},
                            {"propellant_thruster_seconds", x.propellant_thruster_seconds},
                            {"propellant_used_kg", x.propellant_used_kg},
                            {"tank_empty_at_s", x.tank_empty_at_s >= 0.0 ? nlohmann::json(x.tank_empty_at_s) : nlohmann::json()},
                            {"left_volume", x.left_volume},
                            {"volume_rule_tripped", x.volume_rule_tripped},
                            {"estimator_diverged", x.estimator_diverged},
                            {"estimation_error_max_m", x.estimation_error_max_m},
                            {"reacquisitions", x.reacquisitions},
                            {"gyro_saturated_samples", x.gyro_saturated_samples},
                            {"thruster_fault", x.thruster_fault == 0 ? nlohmann::json()
                                                                    : nlohmann::json{{"thruster", x.thruster_fault},
                                                                                     {"kind", x.thruster_fault_kind},
                                                                                     {"detected_at_s", x.thruster_fault_at_s}}},
                            {"fault_residual_peak", x.fault_residual_peak},
                            {"lost_control_jobs", x.lost_control_jobs},
                            {"clock_jumps", x.clock_jumps},
                            {"clock_correction_s", x.clock_correction_s},
                            {"clock_rejected", x.clock_rejected},
                            {"velocity_nulled", x.velocity_nulled},
                            {"telemetry_dropped", x.telemetry_dropped},
                            {"timing", t},
                            {"valves", {{"pulses", x.valves.pulses}, {"timer_closes", x.valves.timer_closes},
                                        {"on_time_error_p99_ms", x.valves.on_time_error_p99_ms},
                                        {"overstay_max_ms", x.valves.overstay_max_ms}}},
                            {"tracking", tr},
                            {"tracking_dropped", x.tracking_dropped}});
    if (x.major_faults_after_start >= 0)
      j["spheres"].back()["flight_threads_after_start"] = {{"major_faults", x.major_faults_after_start},
                                                          {"allocations", x.allocations_after_start}};
  }
  j["telemetry_files"] = s.telemetry_files;
  if (!s.raw_logs.empty()) {
    j["raw_logs"] = nlohmann::json::array();
    for (const exec::RecorderStats& r : s.raw_logs)
      j["raw_logs"].push_back({{"path", r.path}, {"records", r.written}, {"dropped", r.dropped}, {"waits", r.waits},
                               {"imu", r.imu}, {"ir", r.ir}, {"tof", r.tof}, {"valves", r.valves}, {"truth", r.truth}});
  }
  for (const auto& [k, v] : s.extra.items()) j[k] = v;
  return j;
}

}  // namespace spheres::sim
