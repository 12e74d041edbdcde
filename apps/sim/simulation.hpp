// The simulation harness behind `sphere_sim run` and the scenario tests: loads a maneuver table
// (SCI plan, plant scenario, PADS configuration), builds the plant, one Vehicle per sphere, the
// ground station, and flies it with the lockstep or the real-time scheduler. It is the only place
// where flight software and plant meet, through hal::Hardware (docs/DESIGN.md §2).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spheres/config/overrides.hpp"
#include "spheres/estimation/pads_config.hpp"
#include "spheres/executive/cpu_profile.hpp"
#include "spheres/executive/realtime_scheduler.hpp"
#include "spheres/executive/session_recorder.hpp"
#include "spheres/executive/tasks.hpp"
#include "spheres/executive/telemetry.hpp"
#include "spheres/executive/vehicle.hpp"
#include "spheres/util/run_directory.hpp"

namespace spheres::plant {
class Plant;
struct ValveTiming;
struct PlantScenario;
struct SphereSetup;
}
namespace spheres::exec {
class FlightSoftware;
}
namespace spheres::config {
class Node;
}

namespace spheres::sim {

struct SimOptions {
  std::string table;                       ///< maneuver table path
  /// Lockstep paced for viewing: simulated seconds per wall second (1, 10, 100; 0: as fast as it
  /// goes). Paced, the telemetry files are flushed every 0.2 s of wall time, so a viewer that
  /// reads them (sphere_view --follow) sees the rows as they come.
  double pace = 0.0;
  /// Values set at key paths of the table before it is read (config/overrides.hpp: --set).
  std::vector<config::Override> overrides;
  std::optional<std::uint64_t> seed;       ///< overrides simulation.seed
  bool realtime = false;                   ///< real-time scheduler instead of lockstep
  /// Lockstep: milliseconds in which nothing happens are flown in one go (quiet spans,
  /// LockstepScheduler::set_quiet_spans); the same bytes either way. Off: every one stepped.
  bool quiet_spans = true;
  std::string out_dir;                     ///< telemetry CSVs and summary.json; empty: none
  /// How an existing out_dir (and record_dir) is treated: the library's default clears an earlier
  /// run's files; sphere_sim run --out DIR without --force refuses a non-empty folder.
  util::RunDirectory::Reuse out_reuse = util::RunDirectory::Reuse::ReplaceOurs;
  /// Telemetry records written per second at most (DecimatingSink); empty: every control job's.
  std::optional<double> telemetry_rate_hz;
  /// Raw session logs (src/core/RAWLOG.md): per sphere sphereN.rawlog (sensors, through an
  /// exec::SessionRecorder) and sphereN.truth.rawlog (the plant's state every 10 ms); empty: none.
  std::string record_dir;
  bool progress = false;                   ///< live progress on stderr
  bool memory_telemetry = false;           ///< keep every record in memory (tests)
  bool validate_contracts = false;         ///< SCI validation mode (tests)
  std::optional<estimation::FilterKind> filter;  ///< overrides pads.filter
  /// Real time only: called at the start of every job (stall injection in tests).
  std::function<void(exec::TaskId, int)> job_hook;
  /// Overrides simulation.duration_limit [s] (benchmarks fly a table for a set time).
  std::optional<double> duration_limit;
  /// Real time only: keeps every propulsion tick's lateness here (reserved by the caller).
  exec::LatenessTrace* lateness_trace = nullptr;
  /// Lockstep only (sphere_sim bench speed): where the flight's time goes, part by part
  /// (cpu_profile.hpp). Owned by the caller; ignored in real time.
  exec::CpuProfile* profile = nullptr;
};

/// The simulation's judgement of a flight with the truth it has (the flight software cannot see it).
constexpr double kDivergedDistance = 0.1;  ///< [m] |estimate − truth| beyond this …
constexpr double kDivergedSeconds = 5.0;   ///< … for longer than this: the estimator diverged
constexpr double kDefaultTargetTolerance = 0.1;  ///< [m] simulation.target_tolerance

struct TaskTiming {
  std::string task;
  std::uint64_t jobs = 0, overruns = 0;
  std::uint64_t skipped_periods = 0;  ///< releases skipped after overruns (real time)
  std::uint64_t run_measured = 0;  ///< jobs whose run time was measured (lockstep samples them)
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
  double late_1ms_pct = 0;  ///< percent of jobs that woke 1 ms or more late (real time)
  double run_min_us = 0, run_avg_us = 0, run_max_us = 0;
};

/// The valve driver's figures of one sphere (plant::ValveTiming).
struct ValveFigures {
  std::uint64_t pulses = 0, timer_closes = 0;
  double on_time_error_p99_ms = 0.0, overstay_max_ms = 0.0;
};

struct SphereSummary {
  int id = 0;
  int tests_expected = 0;
  int tests_completed = 0;
  int maneuvers_run = 0;
  double final_position_error_m = 0.0;      ///< |target − true position| when the last test ended
  double final_attitude_error_deg = 0.0;
  double estimation_position_rms_m = 0.0;   ///< |estimate − truth| every 100 ms once PADS has a fix
  double estimation_attitude_rms_deg = 0.0;
  double propellant_thruster_seconds = 0.0;  ///< valve-open seconds while the tank had propellant
  double propellant_used_kg = 0.0;
  double tank_empty_at_s = -1.0;            ///< when the tank ran dry (no thrust after it); < 0: never
  bool left_volume = false;             ///< the TRUE shell came within 1 mm of a wall (touched it)
  bool volume_rule_tripped = false;     ///< the flight software's own rule (4.2.4) disabled the thrusters
  bool estimator_diverged = false;      ///< |estimate − truth| > kDivergedDistance for > kDivergedSeconds
  double estimation_error_max_m = 0.0;  ///< worst |estimate − truth| once powered (100 ms samples)
  std::uint64_t reacquisitions = 0;     ///< PADS restarts from its memoryless fix
  std::uint64_t gyro_saturated_samples = 0;  ///< IMU samples PADS saw with a gyro at its range
  /// The thruster fault the executive detected (it aborted the test): 0 none.
  int thruster_fault = 0;
  std::string thruster_fault_kind;     ///< "stuck open" | "stuck closed"
  double thruster_fault_at_s = -1.0;   ///< onboard time of the detection
  double fault_residual_peak = 0.0;    ///< the detector's largest match, in thrusters (threshold 0.5)
  std::uint64_t lost_control_jobs = 0; ///< control jobs that held the thrusters: PADS had lost the sphere
  std::uint64_t clock_jumps = 0;       ///< jumps of the sensor stamping clock taken out (sensor_clock.hpp)
  double clock_correction_s = 0.0;     ///< what they add up to
  std::uint64_t clock_rejected = 0;    ///< IR/ToF events whose stamps could not be placed
  bool velocity_nulled = false;
  std::uint64_t telemetry_dropped = 0;
  std::vector<TaskTiming> timing;
  ValveFigures valves;
  /// Real time over the HIL: the sphere's own executive process's flight threads after start
  /// (in process, one set of threads serves every sphere: SimSummary::realtime). -1: unknown.
  std::int64_t major_faults_after_start = -1, allocations_after_start = -1;
  /// Mean |target − true position| of each maneuver flown (test maneuvers only), in order.
  struct ManeuverTracking {
    int test = 0;
    int maneuver = 0;
    double duration_s = 0.0;
    double mean_position_error_m = 0.0;
  };
  std::vector<ManeuverTracking> tracking;
  /// Maneuvers flown beyond the reserved `tracking` entries (4096 per sphere): counted, not listed.
  std::uint64_t tracking_dropped = 0;
};

struct SimSummary {
  double sim_seconds = 0.0;
  double wall_seconds = 0.0;
  double speedup = 0.0;
  /// Lockstep: the milliseconds flown in quiet spans (no task had work, the plant nothing to
  /// deliver; LockstepScheduler::skip_quiet) and how many spans.
  std::int64_t quiet_ms = 0;
  std::uint64_t quiet_spans = 0;
  std::int64_t busy_ms = 0;  ///< milliseconds flown in busy spans (LockstepScheduler::busy_ms_run)
  std::uint64_t busy_spans = 0;
  /// Of busy_ms, those the plant took whole in pulses' steady parts, and in how many runs
  /// (plant::PlantCounters::busy_coasted_steps, busy_coasts).
  std::int64_t busy_coasted_ms = 0;
  std::uint64_t busy_coasts = 0;
  std::uint64_t seed = 0;
  std::string scheduler;     ///< "lockstep" | "realtime"
  std::string table;         ///< the table flown, absolute (sphere_view finds the scene by it)
  std::string realtime_notice;
  exec::RealtimeReport realtime;  ///< real time only: privileges granted, faults and allocations after start
  bool completed = false;    ///< every expected test completed
  /// 0 success; 1 a test did not finish within the duration limit, or a sphere was lost: its
  /// estimator diverged, it left the volume, or it ended farther than simulation.target_tolerance
  /// from its last target (judged with the plant's truth; reasons in `failures`); 2 the run was
  /// stopped by an error (`error`: a module that threw, a file that could not be written);
  /// 128 + signal when interrupted.
  int exit_code = 0;
  /// The error that stopped the run, one line, or empty. The files written until then are flushed
  /// and closed, and this summary says so.
  std::string error;
  int interrupted_by_signal = 0;  ///< SIGINT/SIGTERM that stopped the run (0: not interrupted)
  std::vector<std::string> failures;
  double target_tolerance = 0.1;  ///< [m]
  std::vector<SphereSummary> spheres;
  std::vector<std::string> telemetry_files;
  std::vector<exec::RecorderStats> raw_logs;  ///< with SimOptions::record_dir, in the order written
  nlohmann::json extra = nlohmann::json::object();  ///< further top-level sections (sphere_plant: "hil")
};

/// Exit code of a run stopped by an error, and of bad input or a bad environment (sphere_sim).
constexpr int kExitError = 2;

ValveFigures valve_figures(const plant::ValveTiming& v);
nlohmann::json to_json(const SimSummary& s);
/// summary.json, written whole or not at all (util::write_file_atomically); throws naming the file.
void write_summary(const std::string& path, const SimSummary& s);
/// "SIGINT", "SIGTERM", or "signal N".
std::string signal_name(int signal);

/// The run's limits from a table's simulation section (simulation.duration_limit, .target_tolerance).
struct RunLimits {
  double duration_limit = 600.0;  ///< [s]
  double target_tolerance = kDefaultTargetTolerance;  ///< [m]
};
RunLimits read_run_limits(const config::Node& root);

/// Fills completed, failures and exit_code from the spheres' figures (and target_tolerance): the
/// one judgement of sphere_sim and sphere_plant.
void judge(SimSummary& s);

/// The header facts of a raw log of sphere `s` (kind "sensors" or "truth"): nominal vehicle, test
/// bed and PADS figures from the flight side, seed, IMU rate and air temperature from the plant's
/// scenario (the truth files also name the plant's test bed).
record::SessionInfo session_info(const exec::FlightSoftware& flight, const plant::PlantScenario& scenario,
                                 const plant::SphereSetup& s, const std::string& table, const std::string& kind,
                                 const std::string& recorder);

/// A telemetry CSV row as written [bytes], rounded up from the examples' files (every number in its
/// shortest round-trip form; measured 1 111 bytes a row in example 1, 1 177 in example 3): the
/// estimate sphere_sim run warns with before a long run.
constexpr double kTelemetryRowBytes = 1200.0;
/// sphere_sim run warns before a run whose telemetry may grow beyond this [bytes].
constexpr double kTelemetryWarnBytes = 1e9;
/// sphere_sim run warns before a run of the thesis filter whose duration limit passes this [s]:
/// the filter has no gyro-bias state (M. O. Hilstad, MIT S.M. thesis, 2002, 3.4), the plant's
/// gyro biases walk, and a 24 h hold diverged after 12 h (README, "Soak"); the MEKF estimates them.
constexpr double kThesisFilterWarnSeconds = 7200.0;

/// Truth every this many ms in a truth log.
constexpr hal::Millis kTruthPeriodMs = 10;

class Simulation {
 public:
  /// Loads and checks everything; throws config::ConfigError before anything flies.
  explicit Simulation(const SimOptions& options);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  SimSummary run();
  /// Lockstep only: advances `ms` milliseconds (tests that look at every tick); run() afterwards
  /// continues from there.
  void advance(hal::Millis ms);
  /// Asks a running simulation to stop at the next millisecond; `signal` (SIGINT, SIGTERM) says the
  /// run was interrupted (summary.json run.interrupted, exit code 128 + signal). Any thread.
  void request_stop(int signal = 0);

  plant::Plant& plant();
  exec::Vehicle& vehicle(int id);
  /// The telemetry files' size if the run lasts its whole duration limit [bytes]: records per
  /// second (the control rate, or --telemetry-rate if lower) × kTelemetryRowBytes per sphere.
  double telemetry_estimate_bytes() const;
  const exec::MemorySink& memory(int id) const;  ///< with memory_telemetry
  double duration_limit() const;
  estimation::FilterKind pads_filter() const;  ///< the estimator the spheres fly (pads.filter, --filter)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spheres::sim
