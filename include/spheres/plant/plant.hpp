// The in-process plant: world, thrusters, IMU, ultrasound beacons and radio of 1–3 spheres,
// advanced in fixed 1 ms steps (the propulsion tick), and one hal::Hardware per sphere that
// connects flight software to it. Events (IMU, IR, times of flight, radio) are delivered to each
// sphere's listener at the end of the step in which they occur, spheres in id order.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "spheres/hal/hardware.hpp"
#include "spheres/plant/imu_model.hpp"
#include "spheres/plant/radio.hpp"
#include "spheres/plant/scenario.hpp"
#include "spheres/plant/thrusters.hpp"
#include "spheres/plant/ultrasound.hpp"
#include "spheres/plant/world.hpp"

namespace spheres::plant {

/// One valve change as the propulsion hardware performed it (for timing analysis).
struct ValveSwitch {
  hal::Millis commanded_ms = 0;  ///< the command's at_ms
  hal::Millis applied_ms = 0;    ///< the tick it took effect
  std::uint16_t mask = 0;
};

/// How the valves kept the commanded pulse timing, kept by the plant's thread. A pulse
/// is a valve's opening and its closing. Its commanded on-time runs from the opening command's
/// at_ms to the close the commands gave it (a closing command's at_ms, or the last command's
/// at_ms + open_for_ms); its valve time runs between the ticks the valve really switched. A close
/// timer counts from the tick its command took effect, so a late command shifts a pulse whole.
struct ValveTiming {
  static constexpr int kBins = 64;  ///< 1 ms bins; the last holds everything at or beyond it
  std::uint64_t pulses = 0;
  std::uint64_t timer_closes = 0;   ///< pulses the driver's close timer ended (the tick came late)
  std::array<std::uint64_t, kBins> on_time_error_ms{};  ///< |valve open time − commanded on-time|
  std::int64_t max_on_time_error_ms = 0;
  std::int64_t max_overstay_ms = 0;  ///< longest a valve stayed open past its commanded on-time
  double on_time_error_percentile_ms(double p) const;
  void merge(const ValveTiming& o);
};

struct PlantCounters {
  std::uint64_t steps = 0;
  std::uint64_t imu_samples = 0;
  std::uint64_t flashes = 0;
  std::uint64_t flashes_ignored = 0;   ///< requested while the previous flash's pings were still out
  std::uint64_t tof_frames = 0;
  std::uint64_t valve_commands_dropped = 0;  ///< command queue full
  /// Busy spans' steps taken whole in a pulse's steady part (step_busy's coasting), and the runs.
  std::uint64_t busy_coasted_steps = 0;
  std::uint64_t busy_coasts = 0;
};

class Plant {
 public:
  static constexpr double kStep = 0.001;  ///< [s] fixed step = propulsion tick
  static constexpr int kValveQueue = 16;
  static constexpr int kSwitchLog = 4096;

  explicit Plant(PlantScenario scenario);
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  /// Advances one millisecond.
  void step();
  /// Advances whole milliseconds until time() >= t.
  void run_until(double t);
  /// Quiet spans (the lockstep's, hal::SteppedHardware::quiet_ms): how many of the milliseconds
  /// after now step() would fly with nothing to do but the world's step and the IMU's integrals —
  /// no valve open or commanded, no thrust tail or fault to come, no radio packet to send or
  /// deliver, no flash, no IMU sample due. 0 when the next must be a step().
  hal::Millis quiet_ms() const;
  /// Advances n <= quiet_ms() milliseconds exactly as n step() calls would (the same world steps,
  /// stretches and IMU integrals), skipping the parts that have nothing to do. Throws
  /// std::logic_error when n > quiet_ms().
  void step_quiet(hal::Millis n);
  /// Busy spans (hal::SteppedHardware::busy_ms): as quiet_ms, but valves may be open or commanded
  /// and thrust may be rising or falling — milliseconds whose steps only apply valve commands
  /// already queued, run the driver's close timers, integrate the thrust and step the world, with
  /// no radio packet to send or deliver, no flash, no IMU sample due.
  hal::Millis busy_ms() const;
  /// Advances n <= busy_ms() milliseconds exactly as n step() calls would (the same valve, thrust
  /// and world work each millisecond), skipping the parts that have nothing to do, and calls
  /// after_step() after each step, or once after each run of steps it coasts (below: in them
  /// truth_clear_of_walls() holds after every step for every sphere). Throws std::logic_error
  /// when n > busy_ms().
  /// Coasting: where every sphere's thrust is idle or in a pulse's steady part (the same thrusts
  /// as the last step's, bit for bit), no valve command, close timer, fault or mass update is due
  /// and every body is inside its stretch, powered or not (World::coast_steps), a step would only
  /// repeat the thrust's sums and count: the run of them goes in one call (coast_busy).
  template <class AfterStep>
  void step_busy(hal::Millis n, AfterStep&& after_step) {
    check_busy(n);
    for (hal::Millis k = 0; k < n;) {
      const hal::Millis c = busy_coast_ms(n - k);
      if (c > 0) {
        coast_busy(c);
        k += c;
      } else {
        busy_step();
        ++k;
      }
      after_step();
    }
  }
  void step_busy(hal::Millis n) {
    step_busy(n, [] {});
  }
  /// Milliseconds ahead after each of which truth_clear_of_walls() holds for every sphere (no
  /// contact test runs in them: World::untested_steps). 0 on the lab table.
  hal::Millis walls_clear_ms() const;

  std::int64_t tick() const { return tick_.load(std::memory_order_acquire); }   ///< ms since start
  double time() const { return static_cast<double>(tick()) * kStep; }
  const PlantScenario& scenario() const { return scenario_; }
  int sphere_count() const { return static_cast<int>(spheres_.size()); }
  bool has_sphere(int id) const;

  hal::Hardware& hardware(int sphere_id);
  const BodyState& truth(int sphere_id) const;
  /// The sphere's true geometric centre within `slack` [m], without reading its whole state (see
  /// World::centre_bound): for a test that needs the exact truth only near a bound.
  Vec3 truth_centre_bound(int sphere_id, double& slack) const;
  /// True when the sphere's shell is known to be more than 2 mm from every wall now, without a test
  /// (World::clear_of_walls).
  bool truth_clear_of_walls(int sphere_id) const;
  const ThrusterBank& thrusters(int sphere_id) const;
  /// Gives the sphere a full propellant tank now (ThrusterBank::replace_tank) and the world its
  /// full-tank mass properties: the crew's housekeeping between tests (4.3), for long runs.
  void replace_tank(int sphere_id);
  const ImuModel& imu(int sphere_id) const;
  /// The most recent valve switches of a sphere, oldest first (a ring of kSwitchLog entries).
  std::vector<ValveSwitch> valve_log(int sphere_id) const;
  const ValveTiming& valve_timing(int sphere_id) const;

  RadioChannel& radio(hal::Channel channel);
  /// The ground station (laptop) end of the STL channel.
  void set_ground_listener(hal::HardwareListener* listener) { ground_listener_ = listener; }
  bool ground_send(const hal::RadioPacket& packet);

  const Ultrasound& ultrasound() const { return ultrasound_; }
  const World& world() const { return world_; }
  const PlantCounters& counters() const { return counters_; }

 private:
  struct SphereSim;
  class InProcessHardware;
  SphereSim& sphere(int id);
  const SphereSim& sphere(int id) const;
  void apply_valves();
  void apply_thrust();
  void update_mass(SphereSim& s);
  hal::Millis eventless_ms() const;
  void check_busy(hal::Millis n) const;
  void busy_step();
  hal::Millis busy_coast_ms(hal::Millis limit) const;
  void coast_busy(hal::Millis n);
  void step_world();
  hal::Millis steady_until_tick(const SphereSim& s) const;
  hal::Millis driver_due_tick(const SphereSim& s) const;
  void log_switch(SphereSim& s, hal::Millis commanded_ms, std::uint16_t mask);
  void end_pulse(SphereSim& s, std::size_t thruster, hal::Millis commanded_close, bool by_timer);
  void start_flash(int master_id);
  void ping(int tx);
  bool beacon_dead(int tx, double t) const;    // a beacon_dead fault of any sphere
  static bool radio_lost(const SphereSim& s, double t);  // a radio_loss fault of s
  static hal::Micros stamp_offset_us(const SphereSim& s, double t);  // its clock_jump faults by t
  void deliver_events();

  PlantScenario scenario_;
  World world_;
  Ultrasound ultrasound_;
  RadioChannel sts_, stl_;
  std::vector<std::unique_ptr<SphereSim>> spheres_;
  hal::HardwareListener* ground_listener_ = nullptr;
  std::atomic<std::int64_t> tick_{0};  // read by flight threads in real time (their clock)
  PlantCounters counters_;

  // The flash in progress: pings still to send and when its frames are complete.
  bool flash_active_ = false;
  double flash_time_ = 0.0;
  int flash_master_ = 0;
  std::array<bool, hal::kTransmitters> pinged_{};
  double frame_done_time_ = 0.0;
  // Fixed once the spheres are built (the scenario's testbed, spheres and faults do not change):
  // each transmitter's ping delay after the flash, −1 for a sphere not flying, and whether any
  // sphere has a beacon_dead fault (a flash with one is stepped whole, eventless_ms).
  std::array<double, hal::kTransmitters> ping_delay_{};
  bool beacon_dead_faults_ = false;
  std::vector<Occluder> occluders_;  // scratch, sized at construction
};

}  // namespace spheres::plant
