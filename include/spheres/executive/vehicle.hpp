// One sphere's flight software (docs/DESIGN.md §3): the subsystem state of Table 4.1 as plain structs
// owned by this object (no globals: one process flies three spheres), the four tasks, and the
// hardware listener that feeds them. Tasks hand data to each other only through lock-free
// buffers (SPSC rings, seqlocks), each datum with one writer:
//   hardware events → rings → PADS task → SeqLock<State> → control and propulsion
//   radio (background) → rings → control (commands, SCI messages); control → rings → background
//   control → SeqLock<PropulsionCommand> → propulsion → valves
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include "spheres/estimation/estimator.hpp"
#include "spheres/executive/cpu_profile.hpp"
#include "spheres/executive/housekeeping.hpp"
#include "spheres/executive/propulsion.hpp"
#include "spheres/executive/radio_protocol.hpp"
#include "spheres/executive/tasks.hpp"
#include "spheres/executive/telemetry.hpp"
#include "spheres/executive/sensor_clock.hpp"
#include "spheres/executive/thruster_fault_detector.hpp"
#include "spheres/hal/hardware.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/sci/runner.hpp"
#include "spheres/sci/types.hpp"
#include "spheres/util/seqlock.hpp"
#include "spheres/util/spsc_ring.hpp"

namespace spheres::exec {

/// The maneuvers a vehicle can fly: its part of the loaded table plus the housekeeping maneuvers
/// of B.3.6 (station keeping; nulling residual velocity after a test). Implemented over the SCI
/// (see sci_program.hpp); step() must not allocate.
class ManeuverProgram {
 public:
  enum class Special { StationKeep, NullVelocity };
  virtual ~ManeuverProgram() = default;
  virtual int maneuver_count(int test) const = 0;  ///< 0 when this sphere has no such test
  virtual void start(int test, int maneuver) = 0;  ///< resets every module of the maneuver
  virtual void start_special(Special which) = 0;
  virtual void step(const sci::ControlInputs& in, sci::ControlOutputs& out) = 0;
  /// Profiling (lockstep): every module's time goes to its kind's entry; null switches it off.
  virtual void set_module_times(sci::ModuleKindTimes* /*times*/) {}
};

struct VehicleSetup {
  int id = 1;
  bool pads_master = false;
  int control_frequency = sci::kDefaultControlFrequency;  ///< [Hz] 1..25
  double global_period = 1.0;            ///< [s] PADS master's IR flash period; 0 = no flashes
  std::uint8_t participants = 0;         ///< bit k = sphere k takes part (init_comm)
  State initial_estimate;                ///< PADS starts here at power on (init.position of the table)
  const VehicleModel* model = nullptr;
  const Testbed* testbed = nullptr;
  estimation::PadsConfig pads;
};

/// ctrl (B.2.1): owned by the control task. The reference's fDoControl, fTestReset and fTestDone
/// flags are the housekeeping phase here (housekeeping.hpp).
struct CtrlData {
  Phase phase = Phase::Off;      ///< the housekeeping state
  int test = 0;                  ///< testNum (0: station keeping or idle)
  int maneuver = 0;              ///< maneuverNum
  int control_frequency = 10;    ///< [Hz]
  double test_time = 0.0;        ///< [s]
  double maneuver_time = 0.0;    ///< [s]
  sci::ControlOutputs out;       ///< target, error, control, on-times of the last step
  sci::SphereShared shared;      ///< pads.state1..3, fReady, commanded/forced maneuvers
};

/// sys (B.2.3).
struct SysData {
  int id = 1;
  bool pads_master = false;
  std::atomic<bool> powered{false};
  std::atomic<std::int64_t> spheres_time_offset_ms{0};  ///< spheresTime = onboard + offset
  std::atomic<std::int64_t> tstamp_next_ir_ms{-1};      ///< tstampNextIR, from the master
};

/// comm: radio counters (background task).
struct CommData {
  // Atomic: the background task counts, report() may read them from any thread.
  std::atomic<std::uint64_t> received{0}, sent{0}, send_refused{0}, malformed{0}, dropped_rings{0};
};

/// A snapshot for displays and the simulation harness, published through a seqlock.
struct VehicleStatus {
  Phase phase = Phase::Off;
  int test = 0;
  int maneuver = 0;
  double position_error = 0.0;        ///< |target − estimate| [m]
  std::array<double, 3> target_position{};  ///< the current target (for tracking figures)
  int tests_completed = 0;
  int maneuvers_run = 0;
  bool velocity_nulled = false;
  bool acquired = false;              ///< PADS has a position and attitude fix
  std::array<double, kStateSize> last_test_target{};  ///< target when the last test ended
};

/// What the vehicle did, for summary.json and tests.
struct VehicleReport {
  int tests_completed = 0;
  int maneuvers_run = 0;
  bool left_volume = false;
  bool aborted = false;
  bool velocity_nulled = false;     ///< the post-test nulling terminated (velocity held) or timed out
  std::uint64_t telemetry_dropped = 0;
  std::uint64_t global_updates = 0, global_rejected = 0;
  std::uint64_t imu_dropped = 0;  ///< IMU samples lost to a full hardware → PADS ring
  std::uint64_t tof_dropped = 0;  ///< ToF frames lost the same way
  std::uint64_t reacquisitions = 0;  ///< PADS restarts from its memoryless fix (lost lock)
  std::uint64_t gyro_saturated_samples = 0;  ///< IMU samples with a gyro at its range
  /// The thruster fault the detector confirmed (thruster_fault_detector.hpp); thruster 0: none.
  /// A fault ends the test as an abort does (thrusters off, control off).
  ThrusterFault thruster_fault;
  double fault_residual_peak = 0.0;  ///< the detector's peak_score(): 1 = a whole thruster
  /// Jumps of the sensor stamping clock taken out (sensor_clock.hpp), what they add up to, and the
  /// IR/ToF events dropped because their stamps could not be placed.
  /// Control jobs whose thrust was held because PADS had lost the estimate (Estimator::lost).
  std::uint64_t lost_control_jobs = 0;
  std::uint64_t clock_jumps = 0;
  hal::Micros clock_correction_us = 0;
  std::uint64_t clock_rejected = 0;
  std::uint64_t radio_received = 0;   ///< packets the background task took off the radio
  std::uint64_t radio_malformed = 0;  ///< … of them dropped as malformed (radio_protocol.hpp)
};

class Vehicle final : public VehicleTasks, public hal::HardwareListener {
 public:
  /// Everything is allocated here; nothing after start.
  Vehicle(const VehicleSetup& setup, hal::Hardware& hardware, ManeuverProgram& program);
  ~Vehicle() override;

  // --- VehicleTasks ---------------------------------------------------------------------------
  int sphere_id() const override { return sys_.id; }
  void propulsion_task(hal::Millis now_ms) override;
  bool propulsion_idle() const override;
  void count_idle_ticks(hal::Millis n, hal::Millis last_ms) override;
  hal::Millis propulsion_steady_ms(hal::Millis now_ms) const override;
  void count_steady_ticks(hal::Millis n, hal::Millis last_ms) override;
  bool pads_has_work() const override;
  void pads_task(hal::Millis now_ms) override;
  int control_period_ms() const override { return 1000 / std::max(1, control_frequency_.load()); }
  void control_task(hal::Millis now_ms) override;
  void background_task(hal::Millis now_ms) override;
  TimingStats& timing(TaskId id) override { return timing_[static_cast<std::size_t>(id)]; }
  void on_overrun(TaskId id) override { overruns_[static_cast<std::size_t>(id)].fetch_add(1, std::memory_order_relaxed); }
  void on_skipped(TaskId id, std::uint64_t periods) override {
    skipped_[static_cast<std::size_t>(id)].fetch_add(static_cast<std::uint32_t>(periods), std::memory_order_relaxed);
  }

  // --- hal::HardwareListener (hardware thread) ------------------------------------------------
  void on_imu(const hal::ImuSample& s) override;
  void on_ir(const hal::IrEvent& e) override;
  void on_tof(const hal::TofFrame& f) override;
  void on_radio(const hal::RadioPacket& p) override;

  /// Data-triggered wake-up of the PADS task (real-time scheduler); null in lockstep.
  void set_pads_wakeup(class Wakeup* w) { pads_wakeup_ = w; }
  /// Telemetry drained by the background task goes here (may be null).
  void set_telemetry_sink(TelemetrySink* sink) { sink_ = sink; }
  /// Real time: the background task leaves the telemetry ring to a thread outside the flight
  /// tasks, which calls drain_telemetry() (a sink opens files and formats text: it allocates and
  /// blocks, which no flight task may do after start). Lockstep: the background task
  /// drains it itself (default), so the files' contents never depend on thread timing.
  void set_telemetry_drained_outside(bool outside) { telemetry_outside_ = outside; }
  /// Writes every record waiting in the telemetry ring to the sink (one consumer at a time).
  void drain_telemetry();
  /// Lockstep profiling (sphere_sim bench speed; one thread): the time the control task spends on
  /// mixer modules and building telemetry records, and the background task on writing them, moves
  /// from those tasks' parts to Mixing and Telemetry. Null switches it off.
  void set_profile(CpuProfile* profile);

  State estimate() const { return published_state_.load(); }
  /// The propulsion task's own state: for lockstep tests, read between milliseconds on the
  /// lockstep's thread (in real time the propulsion thread writes it at any moment).
  const Propulsion& propulsion() const { return prop_; }
  VehicleReport report() const;
  VehicleStatus status() const { return status_.load(); }
  /// As status(), with the version of what was read (SeqLock::load); status_version() is
  /// unchanged while the status is.
  VehicleStatus status(std::uint32_t& version) const { return status_.load(version); }
  std::uint32_t status_version() const { return status_.version(); }
  bool powered() const { return sys_.powered.load(); }
  bool thrusters_enabled() const { return thrusters_enabled_.load(); }
  double spheres_time() const;  ///< test-bed clock [s]
  /// Drains telemetry and the radio now (end of a run): the background task's work, once.
  void flush();

  // --- Look-ahead for the lockstep over a link (HIL, docs/DESIGN.md §7) ------------------------------
  // Called between milliseconds (every task of `now` has run, none of now + 1), from the
  // lockstep's thread. Together they say what the vehicle will command before it must run again,
  // so the plant can step ahead without a round trip per millisecond (conservative synchronisation).
  /// The first millisecond after `now` in which this vehicle may command its hardware in a way
  /// preview_valves() does not foresee, if no new event arrives: its next control job
  /// (`next_control_ms`, the scheduler's), or a background job with radio traffic queued or the
  /// PADS master's IR schedule due. A radio delivery may bring that earlier; a sensor event only
  /// through the volume rule (see preview_valves).
  hal::Millis next_unforeseen_ms(hal::Millis now, hal::Millis next_control_ms) const;
  /// The valve commands the propulsion task will issue in the milliseconds (now, until), in order,
  /// if no new event arrives: it runs a copy of the propulsion state machine over the current
  /// command. Writes at most `capacity` commands to `out` and returns how many; `last_open_ms`
  /// gets the last of those milliseconds with a valve open (now when there is none): an IMU
  /// sample or ToF frame delivered before it could still close valves early (4.2.4 rule 2).
  std::size_t preview_valves(hal::Millis now, hal::Millis until, hal::ValveCommand* out, std::size_t capacity,
                             hal::Millis& last_open_ms) const;

 private:
  static constexpr std::int64_t kNextIrLeadMs = 20;  ///< tstampNextIR goes out this long before the flash
  static hal::ValveCommand valve_command(const Propulsion& prop, hal::Millis now);
  void timed_telemetry(hal::Millis now, const State& est);
  static bool valve_command_changes(const hal::ValveCommand& next, const hal::ValveCommand& sent);
  struct PropulsionCommand {
    std::array<int, hal::kThrusters> on_ms{};
    hal::Millis start_ms = 0;
    std::uint32_t seq = 0;
  };
  struct ControlEvent {
    bool is_ground = true;
    sci::GroundCommandType cmd = sci::GroundCommandType::Enable;
    int test = 0;
    int from = 0;
    sci::SciMessage sci;
  };
  struct OutgoingMessage {
    hal::Channel channel = hal::Channel::STS;
    std::uint8_t to_mask = 0;
    Message msg;
  };

  void handle_event(const ControlEvent& e, hal::Millis now);
  /// Housekeeping: moves to the phase housekeeping_next() gives and runs its entry actions.
  void apply(HousekeepingEvent e, hal::Millis now);
  void start_maneuver(int maneuver);
  void start_special(ManeuverProgram::Special which);
  void run_step(hal::Millis now, const State& est);
  void finish_test();
  void stop_control(hal::Millis now);
  void command_thrusters(const std::array<int, hal::kThrusters>& on, hal::Millis now);
  void send(hal::Channel ch, std::uint8_t to, const Message& m);
  void transmit(const OutgoingMessage& o);
  void push_telemetry(hal::Millis now, const State& est);
  void detect_thruster_fault();
  void publish_status(const State& est);
  void send_sci(const sci::SciMessage& m);
  void radio_in();
  /// The volume rule's test (4.2.4 rule 2) on an estimate: true when the shell would touch a wall.
  bool next_tick_routine() const;  // propulsion: no command to take, the enable kept
  void take_volume_estimate();     // propulsion: the newest estimate judged for the volume rule
  bool outside_volume(const State& est) const;
  /// The propulsion task's enable condition with `left_volume` for the latch.
  bool propulsion_enabled(bool left_volume) const;

  VehicleSetup setup_;
  hal::Hardware& hw_;
  ManeuverProgram& program_;
  std::unique_ptr<estimation::Estimator> estimator_;

  CtrlData ctrl_;
  SysData sys_;
  CommData comm_;
  Propulsion prop_;
  std::array<TimingStats, kTaskCount> timing_{};
  std::array<std::atomic<std::uint32_t>, kTaskCount> overruns_{};  // for telemetry
  std::array<std::atomic<std::uint32_t>, kTaskCount> skipped_{};
  std::atomic<int> control_frequency_{10};
  std::atomic<bool> thrusters_enabled_{false};
  std::atomic<bool> left_volume_{false};
  std::atomic<bool> aborted_{false};
  int tests_completed_ = 0;   // control task; others read status()
  int maneuvers_run_ = 0;
  bool velocity_nulled_ = false;
  std::array<double, kStateSize> last_test_target_{};
  util::SeqLock<VehicleStatus> status_;
  std::atomic<std::uint64_t> global_updates_{0}, global_rejected_{0};
  std::atomic<std::uint64_t> imu_dropped_{0}, tof_dropped_{0};
  std::atomic<std::uint64_t> telemetry_dropped_{0};
  std::atomic<std::uint32_t> power_epoch_{0};
  std::atomic<std::uint64_t> dropped_rx_{0}, dropped_tx_{0};  // ring overflows of other threads
  std::uint32_t seen_power_epoch_ = 0;

  // Hand-over buffers (one writer each).
  util::SpscRing<hal::ImuSample, 64> imu_ring_;        // hardware → PADS
  util::SpscRing<hal::TofFrame, 4> tof_ring_;          // hardware → PADS
  hal::TofFrame tof_in_;  // the PADS task pops frames into it (1.5 KB: zeroing one a tick cost more than PADS's own bookkeeping)
  util::SpscRing<hal::RadioPacket, 64> rx_ring_;       // hardware → background
  util::SpscRing<ControlEvent, 64> control_events_;    // background → control
  util::SpscRing<OutgoingMessage, 64> tx_ring_;        // control → background
  TelemetryRing telemetry_;                            // control → background
  /// A State through a seqlock, stored as its 13 numbers (Eigen types are not trivially copyable).
  class StateLock {
   public:
    void store(const State& s) { lock_.store(s.to_array()); }
    State load() const { return State::from_array(lock_.load()); }
    State load(std::uint32_t& version) const { return State::from_array(lock_.load(version)); }
    std::uint32_t version() const { return lock_.version(); }

   private:
    util::SeqLock<std::array<double, kStateSize>> lock_;
  };
  StateLock published_state_;                          // PADS → control, propulsion, background
  util::SeqLock<PropulsionCommand> prop_command_;      // control → propulsion
  std::array<StateLock, 4> peer_states_;               // background → PADS (inter-sphere ranges)
  std::atomic<std::uint8_t> peer_valid_{0};
  std::atomic<std::uint32_t> prop_seq_{0};
  std::uint32_t prop_seen_seq_ = 0;
  // Propulsion task: the versions of the command and the estimate it last read, and whether that
  // estimate was outside the volume (both change at most at the control and PADS rates, so the
  // 1 kHz tick reads them only when they did).
  std::uint32_t prop_command_version_ = UINT32_MAX, prop_state_version_ = UINT32_MAX;  // odd: never a version read
  bool prop_state_outside_ = false;
  hal::Millis last_command_ms_ = 0;  // control task: start of the last command
  hal::ValveCommand sent_valves_{};
  bool telemetry_outside_ = false;  // propulsion task: valve command last sent to the hardware
  std::atomic<bool> estimator_ready_{false};
  std::atomic<bool> acquired_{false};           // PADS has a position and attitude fix
  // thrustersUsed (B.2.4) as running totals of valve-open ms per thruster: written by the
  // propulsion task only, read by PADS, which turns the increase over its period into the mean
  // torque the thrusters applied (set_commanded_torque: Euler's equations while a gyro saturates).
  std::array<std::atomic<std::int64_t>, hal::kThrusters> thruster_open_ms_{};
  std::array<std::int64_t, hal::kThrusters> pads_seen_open_ms_{};  // PADS task
  hal::Millis pads_torque_ms_ = -1;                                // PADS task: last torque update
  std::array<Vec3, hal::kThrusters> thruster_torque_{};  // body torque of each thruster fully open [N m]
  std::atomic<bool> gyro_saturated_{false};            // PADS → telemetry
  std::atomic<bool> ir_flashed_{false};                // background (PADS master's flash) → telemetry
  std::atomic<std::uint64_t> gyro_saturated_samples_{0};
  std::atomic<std::uint64_t> reacquisitions_{0};
  std::atomic<bool> reinit_estimator_{false};
  // Thruster fault detection (PADS task): openings per thruster (propulsion task) beside the open
  // ms, so that the thrust time is open time less τ per opening (Eq. 2.3).
  std::array<std::atomic<std::int64_t>, hal::kThrusters> thruster_openings_{};
  std::uint16_t prop_last_mask_ = 0;                         // propulsion task
  ThrusterFaultDetector fault_detector_;                      // PADS task
  std::array<std::int64_t, hal::kThrusters> fd_seen_open_ms_{}, fd_seen_openings_{};  // PADS task
  std::atomic<int> fault_thruster_{0};  // PADS → control: ±id confirmed (+ stuck open, − stuck closed)
  std::atomic<hal::Micros> fault_us_{0};
  std::atomic<double> fault_peak_{0.0};  // PADS → report
  SensorClock sensor_clock_;             // hardware thread
  std::atomic<bool> lost_{false};        // PADS → control: the estimator lost the sphere
  std::atomic<std::uint64_t> lost_control_jobs_{0};
  hal::TofFrame tof_scratch_{};          // hardware thread: a frame with its stamp corrected
  bool fault_handled_ = false;          // control task

  // Background task's own state.
  std::int64_t next_flash_ms_ = -1;
  bool next_ir_sent_ = false;
  std::uint32_t telemetry_seq_ = 0;

  class Wakeup* pads_wakeup_ = nullptr;
  TelemetrySink* sink_ = nullptr;
  CpuProfile* profile_ = nullptr;          // lockstep profiling only (set_profile)
  sci::ModuleKindTimes module_times_{};    // … the modules' share of it, per kind
};

}  // namespace spheres::exec
