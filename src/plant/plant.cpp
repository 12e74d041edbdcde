#include "spheres/plant/plant.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>

#include "spheres/util/histogram.hpp"
#include "spheres/util/spsc_ring.hpp"

namespace spheres::plant {
namespace {

// Random stream ids: one per subsystem and sphere, so that draws never shift between subsystems.
constexpr std::uint64_t kStreamScatter = 100, kStreamImu = 200, kStreamUltrasound = 300, kStreamSts = 400,
                        kStreamStl = 401;
constexpr double kMaxFlight = 0.015;  // [s] longest time of flight considered (5 m)
// [rad/s] a quiet stretch starts only this far from a gyro's range: torque-free, ω changes by less
// than 1e-3 rad/s over one at the test bed's rates, so no signal reaches the range inside it.
constexpr double kQuietGyroMargin = 0.01;
// [kg] the mass properties follow the tank every this much propellant (apply_thrust).
constexpr double kMassUpdatePropellant = 1e-4;

// At most n steps from time t, all starting before `until` (the first starts at t; rounding: one
// fewer); n when `until` is +infinity.
hal::Millis steps_before(double until, double t, hal::Millis n) {
  if (!(until < std::numeric_limits<double>::infinity())) return n;
  return until <= t ? 0 : std::min(n, static_cast<hal::Millis>(std::floor((until - t) / Plant::kStep - 1e-6)) + 1);
}

}  // namespace

struct Plant::SphereSim {
  SphereSim(Plant& plant, const SphereSetup& setup, int index);

  int id;
  int index;  // in the world
  const SphereSetup& setup;
  ThrusterBank thrusters;
  ImuModel imu;
  ReceiverGeometry receivers;  // of its vehicle, for the ultrasound
  std::unique_ptr<InProcessHardware> hardware;
  hal::HardwareListener* listener = nullptr;

  util::SpscRing<hal::ValveCommand, kValveQueue> valve_queue;
  util::SpscRing<hal::RadioPacket, 64> radio_out;  // flight software → radio, taken at the next step
  std::array<ValveSwitch, kSwitchLog> switch_log{};
  std::uint64_t switches = 0;
  // The valve driver: what it holds open, each open valve's close timer, and the pulse bookkeeping.
  std::uint16_t driver_mask = 0;
  // A timer runs from the tick its command took effect, as the propulsion task counts an on-time
  // from the tick that takes it (B.2.4): a command applied late shifts its pulse, never shortens it.
  std::array<hal::Millis, hal::kThrusters> close_due{};         // driver time; INT64_MAX: no timer
  std::array<hal::Millis, hal::kThrusters> commanded_close{};   // command time: at_ms + open_for_ms
  std::array<hal::Millis, hal::kThrusters> open_commanded{};    // at_ms of the opening command
  std::array<hal::Millis, hal::kThrusters> open_applied{};      // tick the valve opened
  ValveTiming timing;
  std::atomic<bool> flash_requested{false};
  // The moment of thruster j's unit thrust about the body origin, p_j × d_j: with the directions
  // d_j, the columns of the bank's effectiveness matrix (wrench = B · thrusts).
  std::array<Vec3, kThrusterCount> unit_moment{};
  // The wrench of the last thrusts (apply_thrust): reused while the bank repeats them.
  Vec3 wrench_force = Vec3::Zero(), wrench_moment = Vec3::Zero();
  bool wrench_any = false;
  // 1 / the smallest principal moment of inertia, 5 % up (the tank drains it by ≤ 2 %): bounds a
  // torque's angular acceleration for the powered stretches' gyro check (step_world).
  double inv_min_inertia = 0.0;

  hal::Micros imu_period_us = 10000;
  hal::Micros next_imu_us = 0;
  hal::Micros last_imu_us = 0;
  double mass_update_propellant = 0.0;  // propellant used when the world's mass was last set

  // Events of the current step, delivered at its end.
  bool ir_pending = false;
  hal::IrEvent ir{};
  bool frame_pending = false;
  hal::TofFrame frame{};
};

class Plant::InProcessHardware final : public hal::Hardware {
 public:
  InProcessHardware(Plant& plant, SphereSim& sphere) : plant_(plant), sphere_(sphere) {}
  hal::Micros now_us() const override { return plant_.tick() * 1000; }
  void set_listener(hal::HardwareListener* listener) override { sphere_.listener = listener; }
  void set_valves(const hal::ValveCommand& cmd) override {
    if (!sphere_.valve_queue.push(cmd)) ++plant_.counters_.valve_commands_dropped;
  }
  void request_ir_flash() override { sphere_.flash_requested.store(true, std::memory_order_release); }
  // The flight software's thread only queues; the plant's thread puts packets on the air at the
  // start of its next step, so the channels have one thread (real time) and a fixed order (lockstep).
  bool radio_send(const hal::RadioPacket& packet) override {
    hal::RadioPacket p = packet;
    p.from = static_cast<std::uint8_t>(sphere_.id);  // the radio knows who it belongs to
    return sphere_.radio_out.push(p);
  }

 private:
  Plant& plant_;
  SphereSim& sphere_;
};

namespace {
std::array<double, kThrusterCount> draw_scatter(const SphereSetup& s, std::uint64_t seed) {
  RandomStream rng(seed, kStreamScatter + static_cast<std::uint64_t>(s.id));
  std::array<double, kThrusterCount> e{};
  for (double& x : e) x = rng.normal(s.hardware.thrust_scatter);
  return e;
}
}  // namespace

Plant::SphereSim::SphereSim(Plant& plant, const SphereSetup& s, int idx)
    : id(s.id),
      index(idx),
      setup(s),
      thrusters(s.vehicle, s.hardware, draw_scatter(s, plant.scenario_.seed), s.faults),
      imu(s.vehicle, s.hardware, RandomStream(plant.scenario_.seed, kStreamImu + static_cast<std::uint64_t>(s.id))),
      receivers(receiver_geometry(s.vehicle)) {
  for (std::size_t j = 0; j < kThrusterCount; ++j)
    unit_moment[j] = s.vehicle.thrusters[j].position.cross(s.vehicle.thrusters[j].direction);
  inv_min_inertia = 1.05 / Eigen::SelfAdjointEigenSolver<Mat3>(s.vehicle.inertia, Eigen::EigenvaluesOnly).eigenvalues().minCoeff();
  imu_period_us = static_cast<hal::Micros>(std::llround(1e6 / s.hardware.imu_sample_rate));
  next_imu_us = imu_period_us;
  imu.start(plant.world_.state(idx));
}

Plant::Plant(PlantScenario scenario)
    : scenario_(std::move(scenario)),
      world_(scenario_.testbed, scenario_.spheres),
      ultrasound_(scenario_.testbed, scenario_.ultrasound, RandomStream(scenario_.seed, kStreamUltrasound)),
      sts_(hal::Channel::STS, scenario_.sts, derive_seed(scenario_.seed, kStreamSts)),
      stl_(hal::Channel::STL, scenario_.stl, derive_seed(scenario_.seed, kStreamStl)) {
  std::uint8_t participants = hal::kGroundMask;
  for (std::size_t i = 0; i < scenario_.spheres.size(); ++i) {
    const SphereSetup& s = scenario_.spheres[i];
    auto sim = std::make_unique<SphereSim>(*this, s, static_cast<int>(i));
    sim->hardware = std::make_unique<InProcessHardware>(*this, *sim);
    spheres_.push_back(std::move(sim));
    participants = static_cast<std::uint8_t>(participants | hal::sphere_mask(s.id));
  }
  sts_.set_participants(participants);
  stl_.set_participants(participants);
  occluders_.reserve(hal::kMaxSpheres);
  for (int tx = 0; tx < hal::kTransmitters; ++tx) {
    const auto t = static_cast<std::size_t>(tx);
    ping_delay_[t] = tx < hal::kBeacons ? scenario_.testbed.beacons[t].ping_delay
                     : has_sphere(tx - hal::kBeacons + 1) ? scenario_.testbed.sphere_ping_delays[t - hal::kBeacons]
                                                          : -1.0;
  }
  for (const auto& sp : spheres_)
    for (const SensorFault& f : sp->setup.sensor_faults)
      if (f.type == SensorFaultType::BeaconDead) beacon_dead_faults_ = true;
}

Plant::~Plant() = default;

bool Plant::has_sphere(int id) const {
  return std::any_of(spheres_.begin(), spheres_.end(), [id](const auto& s) { return s->id == id; });
}

Plant::SphereSim& Plant::sphere(int id) {
  for (auto& s : spheres_)
    if (s->id == id) return *s;
  throw std::out_of_range("no sphere " + std::to_string(id) + " in this plant");
}
const Plant::SphereSim& Plant::sphere(int id) const { return const_cast<Plant*>(this)->sphere(id); }

hal::Hardware& Plant::hardware(int id) { return *sphere(id).hardware; }
const BodyState& Plant::truth(int id) const { return world_.state(sphere(id).index); }
Vec3 Plant::truth_centre_bound(int id, double& slack) const { return world_.centre_bound(sphere(id).index, slack); }
bool Plant::truth_clear_of_walls(int id) const { return world_.clear_of_walls(sphere(id).index); }
const ThrusterBank& Plant::thrusters(int id) const { return sphere(id).thrusters; }
const ImuModel& Plant::imu(int id) const { return sphere(id).imu; }
RadioChannel& Plant::radio(hal::Channel c) { return c == hal::Channel::STS ? sts_ : stl_; }

bool Plant::ground_send(const hal::RadioPacket& packet) {
  hal::RadioPacket p = packet;
  p.from = 0;
  return radio(p.channel).send(p, time());
}

std::vector<ValveSwitch> Plant::valve_log(int id) const {
  const SphereSim& s = sphere(id);
  std::vector<ValveSwitch> out;
  const std::uint64_t n = std::min<std::uint64_t>(s.switches, kSwitchLog);
  for (std::uint64_t i = s.switches - n; i < s.switches; ++i) out.push_back(s.switch_log[i % kSwitchLog]);
  return out;
}

void Plant::apply_valves() {
  const double t = time();
  const hal::Millis now = tick();
  for (auto& sp : spheres_) {
    SphereSim& s = *sp;
    hal::ValveCommand cmd;
    // Commands due at or before this tick take effect now, in order; later ones wait.
    while (const hal::ValveCommand* next = s.valve_queue.peek()) {
      if (next->at_ms > now) break;
      s.valve_queue.pop(cmd);
      std::uint16_t applied = cmd.open_mask;
      for (std::size_t j = 0; j < hal::kThrusters; ++j) {
        const bool open = (cmd.open_mask >> j) & 1U;
        if (open) {
          if (!((s.driver_mask >> j) & 1U)) {
            s.open_commanded[j] = cmd.at_ms;
            s.open_applied[j] = now;
          }
          // The pulse keeps the shift its opening took (0 when on time), also when a later command
          // moves its close: it is held open for exactly the commanded on-time.
          const hal::Millis shift = s.open_applied[j] - s.open_commanded[j];
          s.close_due[j] = cmd.open_for_ms[j] > 0 ? cmd.at_ms + cmd.open_for_ms[j] + shift : INT64_MAX;
          s.commanded_close[j] = cmd.open_for_ms[j] > 0 ? cmd.at_ms + cmd.open_for_ms[j] : INT64_MAX;
        } else if ((s.driver_mask >> j) & 1U) {
          if (cmd.at_ms >= s.commanded_close[j] && s.close_due[j] > now) {
            // The pulse's natural end (its on-time ran out in the flight software's count) while
            // the driver still owes it time: its opening came late, so its timer, which keeps that
            // shift, ends it. A propulsion tick that read its clock, stalled and then sent the
            // opening counts the stall as open time; closing here would cut the pulse short.
            applied = static_cast<std::uint16_t>(applied | (1U << j));
          } else {
            // A close before the commanded one cuts the pulse (a shorter new on-time, the
            // thrusters disabled on leaving the volume): at once.
            end_pulse(s, j, std::min(cmd.at_ms, s.commanded_close[j]), false);
          }
        }
      }
      if (applied != s.thrusters.valve_mask() || s.switches == 0) log_switch(s, cmd.at_ms, applied);
      s.driver_mask = applied;
      s.thrusters.command(applied, t);
    }
    // The driver's close timers: a pulse ends on time even when the tick that closes it is late.
    if (s.driver_mask == 0) continue;
    std::uint16_t mask = s.driver_mask;
    for (std::size_t j = 0; j < hal::kThrusters; ++j)
      if (((mask >> j) & 1U) && s.close_due[j] <= now) {
        end_pulse(s, j, s.commanded_close[j], true);
        mask = static_cast<std::uint16_t>(mask & ~(1U << j));
      }
    if (mask != s.driver_mask) {
      log_switch(s, now, mask);
      s.driver_mask = mask;
      s.thrusters.command(mask, t);
    }
  }
}

void Plant::log_switch(SphereSim& s, hal::Millis commanded_ms, std::uint16_t mask) {
  s.switch_log[s.switches % kSwitchLog] = ValveSwitch{commanded_ms, tick(), mask};
  ++s.switches;
}

void Plant::end_pulse(SphereSim& s, std::size_t j, hal::Millis commanded_close, bool by_timer) {
  ValveTiming& vt = s.timing;
  const hal::Millis now = tick();
  // Open time as the valve did it against the on-time the commands asked for (both from the
  // pulse's own opening), so a pulse shifted whole by a late command is no error; one held open
  // past its commanded close is (an overstay).
  const hal::Millis open = now - s.open_applied[j], commanded = commanded_close - s.open_commanded[j];
  const hal::Millis error = std::abs(open - commanded);
  ++vt.pulses;
  if (by_timer) ++vt.timer_closes;
  ++vt.on_time_error_ms[static_cast<std::size_t>(std::min<hal::Millis>(error, ValveTiming::kBins - 1))];
  vt.max_on_time_error_ms = std::max(vt.max_on_time_error_ms, error);
  vt.max_overstay_ms = std::max(vt.max_overstay_ms, open - commanded);
  s.close_due[j] = INT64_MAX;
}

const ValveTiming& Plant::valve_timing(int id) const { return sphere(id).timing; }

double ValveTiming::on_time_error_percentile_ms(double p) const {
  if (pulses == 0) return 0.0;
  const std::size_t i = util::percentile_bin(on_time_error_ms.data(), on_time_error_ms.size(), pulses, p);
  return i < on_time_error_ms.size() - 1 ? static_cast<double>(i) : static_cast<double>(max_on_time_error_ms);
}

void ValveTiming::merge(const ValveTiming& o) {
  pulses += o.pulses;
  timer_closes += o.timer_closes;
  for (std::size_t i = 0; i < on_time_error_ms.size(); ++i) on_time_error_ms[i] += o.on_time_error_ms[i];
  max_on_time_error_ms = std::max(max_on_time_error_ms, o.max_on_time_error_ms);
  max_overstay_ms = std::max(max_overstay_ms, o.max_overstay_ms);
}

void Plant::start_flash(int master_id) {
  flash_active_ = true;
  flash_time_ = time();
  flash_master_ = master_id;
  pinged_.fill(false);
  double last = 0.0;
  for (const Beacon& b : scenario_.testbed.beacons) last = std::max(last, b.ping_delay);
  for (const auto& s : spheres_) last = std::max(last, scenario_.testbed.sphere_ping_delays[static_cast<std::size_t>(s->id - 1)]);
  frame_done_time_ = flash_time_ + last + kMaxFlight;
  ++counters_.flashes;
  for (auto& s : spheres_) {  // the omnidirectional IR flash reaches every sphere at once
    s->ir_pending = true;
    const hal::Micros stamp = tick() * 1000 + stamp_offset_us(*s, time());
    s->ir = hal::IrEvent{stamp, static_cast<std::int8_t>(master_id)};
    s->frame = hal::TofFrame{};
    s->frame.flash_t_us = stamp;
  }
}

void Plant::ping(int tx) {
  Transmitter t;
  int source_id = 0;  // sphere whose transmitter this is (0: wall beacon)
  if (tx < hal::kBeacons) {
    const Beacon& b = scenario_.testbed.beacons[static_cast<std::size_t>(tx)];
    t = {b.position, b.pointing, b.timing_offset};
  } else {
    source_id = tx - hal::kBeacons + 1;
    const SphereSim& src = sphere(source_id);
    t = sphere_transmitter(src.setup.vehicle, world_.state(src.index));
  }
  for (auto& sp : spheres_) {
    SphereSim& s = *sp;
    if (s.id == source_id) continue;
    occluders_.clear();
    for (const auto& o : spheres_)
      if (o->id != s.id && o->id != source_id)
        occluders_.push_back({world_.state(o->index).position, 0.5 * o->setup.vehicle.shell_diameter});
    ultrasound_.measure(tx, t, s.setup.vehicle, s.receivers, world_.state(s.index), occluders_, s.frame);
    for (const SensorFault& f : s.setup.sensor_faults)  // a dead receiver face hears nothing
      if (f.type == SensorFaultType::FaceDead && f.active(time()))
        s.frame.valid[static_cast<std::size_t>(tx)][static_cast<std::size_t>(f.index)] = 0;
  }
}

bool Plant::beacon_dead(int tx, double t) const {
  for (const auto& s : spheres_)
    for (const SensorFault& f : s->setup.sensor_faults)
      if (f.type == SensorFaultType::BeaconDead && f.index == tx + 1 && f.active(t)) return true;
  return false;
}

// The clock_jump faults that have happened by `t`: what this sphere's sensor stamps are off by.
hal::Micros Plant::stamp_offset_us(const SphereSim& s, double t) {
  hal::Micros off = 0;
  for (const SensorFault& f : s.setup.sensor_faults)
    if (f.type == SensorFaultType::ClockJump && t >= f.at) off += static_cast<hal::Micros>(std::llround(f.value * 1e6));
  return off;
}

bool Plant::radio_lost(const SphereSim& s, double t) {
  for (const SensorFault& f : s.setup.sensor_faults)
    if (f.type == SensorFaultType::RadioLoss && f.active(t)) return true;
  return false;
}

// Thrust over [t0, t0 + 1 ms] as each sphere's wrench, and the mass properties the propellant
// used leaves.
void Plant::apply_thrust() {
  const double t0 = time();
  std::array<double, kThrusterCount> f{};
  for (auto& sp : spheres_) {
    SphereSim& s = *sp;
    if (s.thrusters.forces(t0, t0 + kStep, f)) {
      // The bank's thrusts as one wrench, through the effectiveness matrix's columns (the same
      // thrusts as the last step's: the same wrench, bit for bit).
      if (!s.thrusters.forces_repeated()) {
        s.wrench_force.setZero();
        s.wrench_moment.setZero();
        s.wrench_any = false;
        for (std::size_t j = 0; j < kThrusterCount; ++j) {
          if (f[j] == 0.0) continue;
          s.wrench_force += f[j] * s.setup.vehicle.thrusters[j].direction;
          s.wrench_moment += f[j] * s.unit_moment[j];
          s.wrench_any = true;
        }
      }
      if (s.wrench_any) world_.add_body_wrench(s.index, s.wrench_force, s.wrench_moment);
    }
    // Propellant leaves from the tank (2.1.1): mass, centre of mass and inertia follow the tank
    // model of ThrusterBank::mass_properties. Refreshed every 0.1 g (a CoM step of 0.44 µm and an
    // inertia step of 2.5e-7 kg m² with the flight tank) and once more when the tank runs dry.
    const double used = s.thrusters.propellant_used();
    if (used - s.mass_update_propellant > kMassUpdatePropellant ||
        (used > s.mass_update_propellant && s.thrusters.propellant_remaining() <= 0.0))
      update_mass(s);
  }
}

void Plant::update_mass(SphereSim& s) {
  MassProperties mp = s.thrusters.mass_properties();
  if (scenario_.testbed.gravity == GravityMode::Lab) {  // the air carriage, lumped at the CoM as in World
    mp.mass += scenario_.testbed.table.carriage_mass;
    mp.inertia(2, 2) += scenario_.testbed.table.carriage_inertia_z;
  }
  world_.set_mass_properties(s.index, mp.mass, mp.inertia, mp.center_of_mass);
  s.mass_update_propellant = s.thrusters.propellant_used();
}

void Plant::replace_tank(int id) {
  SphereSim& s = sphere(id);
  s.thrusters.replace_tank(time());
  update_mass(s);
}

void Plant::step() {
  const double t0 = time();
  apply_valves();
  for (auto& s : spheres_) {
    hal::RadioPacket p;
    while (s->radio_out.pop(p))
      if (!radio_lost(*s, t0)) radio(p.channel).send(p, t0);  // a radio_loss fault: lost on the way out
  }
  for (auto& s : spheres_) {
    if (s->flash_requested.load(std::memory_order_acquire) && s->flash_requested.exchange(false, std::memory_order_acq_rel)) {
      if (flash_active_) ++counters_.flashes_ignored;
      else start_flash(s->id);
    }
  }

  apply_thrust();
  step_world();

  // Sensors at the new time: the IMU's integrals (step_world), and its sample when one is due.
  const hal::Micros now_us = tick() * 1000;
  for (auto& sp : spheres_) {
    SphereSim& s = *sp;
    if (now_us >= s.next_imu_us) {
      s.next_imu_us += s.imu_period_us;
      const double dt = static_cast<double>(now_us - s.last_imu_us) * 1e-6;
      s.last_imu_us = now_us;
      hal::ImuSample sample = s.imu.sample(now_us, dt);
      for (const SensorFault& sf : s.setup.sensor_faults) {  // bias steps, range faults (a sphere's faults:)
        if (!sf.active(time())) continue;
        const auto axis = static_cast<std::size_t>(sf.index);
        if (sf.type == SensorFaultType::AccelBiasStep) sample.accel[axis] += sf.value;
        if (sf.type == SensorFaultType::GyroBiasStep) sample.gyro[axis] += sf.value;
      }
      for (const SensorFault& sf : s.setup.sensor_faults) {  // after the biases: the range clips what the gyro reads
        if (sf.type != SensorFaultType::GyroSaturation || !sf.active(time())) continue;
        const auto axis = static_cast<std::size_t>(sf.index);
        if (std::fabs(sample.gyro[axis]) < sf.value) continue;
        sample.gyro[axis] = std::copysign(sf.value, sample.gyro[axis]);
        sample.gyro_saturated = static_cast<std::uint8_t>(sample.gyro_saturated | (1U << axis));
      }
      sample.t_us += stamp_offset_us(s, time());
      ++counters_.imu_samples;
      if (s.listener) s.listener->on_imu(sample);
    }
  }
  if (flash_active_) {
    const double t = time();
    for (int tx = 0; tx < hal::kTransmitters; ++tx) {
      if (pinged_[static_cast<std::size_t>(tx)]) continue;
      const double delay = ping_delay_[static_cast<std::size_t>(tx)];
      if (delay < 0.0 || (tx < hal::kBeacons && beacon_dead(tx, t))) {  // absent, or a beacon_dead fault
        pinged_[static_cast<std::size_t>(tx)] = true;
        continue;
      }
      if (t + 1e-9 >= flash_time_ + delay) {
        ping(tx);
        pinged_[static_cast<std::size_t>(tx)] = true;
      }
    }
    if (t + 1e-9 >= frame_done_time_) {
      flash_active_ = false;
      for (auto& s : spheres_) s->frame_pending = true;
    }
  }
  deliver_events();
}

// The tick before which this step's thrust stays as it is (World::plan_powered): the bank's
// steady part of a pulse, cut by the next queued command and the driver's next close timer (both
// act in apply_valves at their tick); this tick when nothing is steady. A command sent later ends
// the world's stretch where it changes the wrench.
hal::Millis Plant::steady_until_tick(const SphereSim& s) const {
  const double t0 = time();
  const double until = s.thrusters.steady_until(t0);
  if (!(until > t0)) return tick();
  const hal::Millis m = std::isinf(until) ? INT64_MAX : static_cast<hal::Millis>(std::floor(until / kStep));  // a fault: at or before its step
  return std::min(m, driver_due_tick(s));
}

// The tick at which apply_valves next has work for the sphere: a queued command's, or a close
// timer's of a valve the driver holds; INT64_MAX when none.
hal::Millis Plant::driver_due_tick(const SphereSim& s) const {
  hal::Millis m = INT64_MAX;
  if (const hal::ValveCommand* next = s.valve_queue.peek()) m = next->at_ms;
  for (std::size_t j = 0; j < hal::kThrusters; ++j)
    if ((s.driver_mask >> j) & 1U) m = std::min(m, s.close_due[j]);
  return m;
}

// The world's step, its quiet stretches planned, and each IMU's integrals over it.
void Plant::step_world() {
  // Quiet stretches (world.hpp) must end by the IMU's next sample, and may start only while no gyro
  // signal is near its range (inside one the IMU cannot clip per step).
  for (auto& sp : spheres_) {
    SphereSim& s = *sp;
    if (world_.in_quiet_stretch(s.index)) continue;  // planned when it began
    const Vec3& w = world_.state(s.index).rate;
    const VehicleModel& v = s.setup.vehicle;
    bool allowed = true;
    for (std::size_t i = 0; i < 3; ++i)
      if (std::fabs(v.imu.gyros[i].axis.dot(w)) + std::fabs(s.imu.gyro_bias()[i]) > v.imu.gyro_range - kQuietGyroMargin)
        allowed = false;
    world_.plan_quiet(s.index, allowed, (s.next_imu_us + 999) / 1000);
    hal::Millis steady = steady_until_tick(s);
    if (steady > tick() && allowed) {
      // Inside a powered stretch the torque turns the rate too, by up to |J⁻¹T| over the stretch
      // (≤ 10 steps): no gyro may reach its range meanwhile either (the IMU takes the stretch
      // whole and clips nothing inside it). |T| about the centre of mass, which the tank moves by
      // under 1 mm.
      const double torque = s.wrench_moment.norm() + (v.center_of_mass.norm() + 0.002) * s.wrench_force.norm();
      const double turn = torque * s.inv_min_inertia * static_cast<double>(World::kMaxQuietSteps) * kStep;
      for (std::size_t i = 0; i < 3; ++i)
        if (std::fabs(v.imu.gyros[i].axis.dot(w)) + std::fabs(s.imu.gyro_bias()[i]) + turn > v.imu.gyro_range - kQuietGyroMargin)
          steady = tick();
    }
    world_.plan_powered(s.index, steady);
  }
  world_.step(kStep);
  tick_.fetch_add(1, std::memory_order_release);
  ++counters_.steps;
  // The IMU integrates every step and reports the means over its sample period (imu_model.hpp):
  // thruster pulses cannot alias into its samples. A quiet stretch gives its steps' share whole,
  // when it ends.
  for (auto& sp : spheres_) {
    SphereSim& s = *sp;
    QuietStretch quiet;
    if (world_.take_quiet(s.index, quiet)) s.imu.accumulate(quiet);
    if (!world_.stepped_quietly(s.index)) s.imu.accumulate(world_.state(s.index), world_.gravity());
  }
}

hal::Millis Plant::quiet_ms() const {
  const double t = time();
  for (const auto& sp : spheres_) {
    const SphereSim& s = *sp;
    // Anything the flight software handed over, or the driver still holds open, is a step's work.
    if (!s.valve_queue.empty() || s.driver_mask != 0) return 0;
  }
  hal::Millis n = eventless_ms();
  for (const auto& sp : spheres_) {
    if (n <= 0) break;
    // Steps from now whose start is before the end of a thrust tail or a fault to come.
    n = steps_before(sp->thrusters.quiet_until(t), t, n);
  }
  return n;
}

// The steps from now that send, sample and deliver nothing (what quiet and busy spans share):
// no radio packet to send or in flight past its arrival, no flash requested or pinging, no IMU
// sample due, no event waiting.
hal::Millis Plant::eventless_ms() const {
  const hal::Millis now = tick();
  hal::Millis n = std::numeric_limits<hal::Millis>::max();
  for (const auto& sp : spheres_) {
    const SphereSim& s = *sp;
    if (!s.radio_out.empty() || s.flash_requested.load(std::memory_order_acquire) || s.ir_pending || s.frame_pending)
      return 0;
    // The step whose end reaches the next IMU sample delivers it: ms ceil(next_imu_us / 1000).
    n = std::min(n, (s.next_imu_us + 999) / 1000 - now - 1);
  }
  // A flash in progress: quiet until the step that sends its next ping or completes its frames
  // (step m does either when m kStep + 1e-9 reaches its time, as in step()). A beacon_dead fault
  // is judged at every step of a flash, so a flash with one anywhere is stepped whole.
  if (flash_active_) {
    if (beacon_dead_faults_) return 0;
    double next = frame_done_time_;
    for (int tx = 0; tx < hal::kTransmitters; ++tx) {
      if (pinged_[static_cast<std::size_t>(tx)]) continue;
      const double delay = ping_delay_[static_cast<std::size_t>(tx)];
      if (delay < 0.0) return 0;  // absent: marked at the next step
      next = std::min(next, flash_time_ + delay);
    }
    hal::Millis m = now + 1;
    while (m <= now + n && !(static_cast<double>(m) * kStep + 1e-9 >= next)) ++m;
    n = std::min(n, m - now - 1);
  }
  // deliver_until(m kStep) hands out the arrivals at or before it: step m is quiet when m kStep < arrival.
  for (const RadioChannel* ch : {&sts_, &stl_}) {
    const double a = ch->next_arrival();
    if (!(a < std::numeric_limits<double>::infinity())) continue;
    // The first step that would deliver it, m: the least m > now with m kStep >= a.
    hal::Millis m = std::max<hal::Millis>(now + 1, static_cast<hal::Millis>(std::floor(a / kStep)));
    while (m > now + 1 && static_cast<double>(m - 1) * kStep >= a) --m;
    while (static_cast<double>(m) * kStep < a) ++m;
    n = std::min(n, m - now - 1);
  }
  return std::max<hal::Millis>(n, 0);
}

hal::Millis Plant::busy_ms() const { return eventless_ms(); }

void Plant::check_busy(hal::Millis n) const {
  if (n > busy_ms()) throw std::logic_error("Plant::step_busy: " + std::to_string(n) + " ms asked, " + std::to_string(busy_ms()) + " busy");
}

// step() less what has nothing to do in a busy span's steps: no radio packet to send, no flash to
// start or ping, no IMU sample, nothing to deliver (busy_ms). Nothing outside the plant runs
// between them, so none of that can appear before the span ends.
void Plant::busy_step() {
  apply_valves();
  apply_thrust();
  step_world();
}

// The busy steps ahead (at most `limit`) that coast_busy may take whole; 0 when the next one must
// be stepped (step_busy).
hal::Millis Plant::busy_coast_ms(hal::Millis limit) const {
  hal::Millis n = std::min<hal::Millis>(limit, world_.coast_steps(kStep, /*wrenches_as_planned=*/true));
  if (n <= 0) return 0;
  const hal::Millis now = tick();
  const double t = time();
  for (const auto& sp : spheres_) {
    const SphereSim& s = *sp;
    // The world's stretch must be what the steps would bring: powered for a pulse's steady part,
    // unpowered for an idle bank. (A stretch that began in a step with a thrust tail is powered
    // while the bank is already idle: the next step ends it.)
    const bool powered = world_.in_powered_stretch(s.index);
    if (s.thrusters.valve_mask() == 0) {
      if (powered) return 0;
      // Idle: as quiet_ms, the valves closed, the tail gone, no fault to act; apply_valves has
      // nothing due (a command, or a close timer of a valve a fault holds closed).
      const hal::Millis due = driver_due_tick(s);
      if (due != INT64_MAX) n = std::min(n, due - now);
      n = steps_before(s.thrusters.quiet_until(t), t, n);
      continue;
    }
    // A pulse: its steady part (the thrusts and so the wrench repeated), up to the next command,
    // close timer or fault (steady_until_tick), the step the tank would run dry in and the step
    // that updates the mass (apply_thrust).
    if (!s.thrusters.forces_repeated() || powered != s.wrench_any) return 0;
    n = std::min(n, steady_until_tick(s) - now);
    if (n <= 0) return 0;
    n = s.thrusters.repeated_steps(now, kStep, n, s.mass_update_propellant, kMassUpdatePropellant);
  }
  return std::max<hal::Millis>(n, 0);
}

// n busy steps that busy_coast_ms allows: each bank's sums as forces() would make them (the
// wrench the world's stretches were planned with is the one those steps would add) and the world
// counting.
void Plant::coast_busy(hal::Millis n) {
  const hal::Millis now = tick();
  for (hal::Millis k = 0; k < n; ++k) {
    const double t0 = static_cast<double>(now + k) * kStep;  // time() at that step, as apply_thrust
    for (auto& sp : spheres_) sp->thrusters.coast_step(t0, t0 + kStep);
  }
  world_.coast(n, kStep, /*wrenches_as_planned=*/true);
  tick_.fetch_add(n, std::memory_order_release);
  counters_.steps += static_cast<std::uint64_t>(n);
  counters_.busy_coasted_steps += static_cast<std::uint64_t>(n);
  ++counters_.busy_coasts;
}

void Plant::step_quiet(hal::Millis n) {
  if (n > quiet_ms()) throw std::logic_error("Plant::step_quiet: " + std::to_string(n) + " ms asked, " + std::to_string(quiet_ms()) + " quiet");
  // Where every body is inside its stretch, the world only counts the steps (World::coast).
  for (hal::Millis k = 0; k < n;) {
    const hal::Millis c = std::min<hal::Millis>(n - k, world_.coast_steps(kStep));
    if (c > 0) {
      world_.coast(c, kStep);
      tick_.fetch_add(c, std::memory_order_release);
      counters_.steps += static_cast<std::uint64_t>(c);
      k += c;
    } else {
      step_world();
      ++k;
    }
  }
}

hal::Millis Plant::walls_clear_ms() const { return world_.untested_steps(kStep); }

void Plant::deliver_events() {
  for (auto& sp : spheres_) {
    SphereSim& s = *sp;
    if (s.ir_pending) {
      s.ir_pending = false;
      if (s.listener) s.listener->on_ir(s.ir);
    }
    if (s.frame_pending) {
      s.frame_pending = false;
      ++counters_.tof_frames;
      if (s.listener) s.listener->on_tof(s.frame);
    }
  }
  const double t = time();
  for (RadioChannel* ch : {&sts_, &stl_}) {
    ch->deliver_until(t, [this](int node, const hal::RadioPacket& p) {
      if (node == 0) {
        if (ground_listener_) ground_listener_->on_radio(p);
        return;
      }
      for (auto& s : spheres_)
        if (s->id == node && s->listener && !radio_lost(*s, time())) s->listener->on_radio(p);
    });
  }
}

void Plant::run_until(double t) {
  while (time() + 1e-12 < t) step();
}

}  // namespace spheres::plant
