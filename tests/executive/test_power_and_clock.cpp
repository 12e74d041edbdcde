// Power off/on (4.2.4) and the test-bed clock (B.2.3: spheresTime set to tstampNextIR at the
// IR flash).
#include <catch2/catch.hpp>

#include "../support/temp_file.hpp"
#include "scenario_support.hpp"
#include "spheres/executive/radio_protocol.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

TEST_CASE("power off stops everything, power on starts from a clean state", "[executive][rules][power]") {
  sim::Simulation s(test::lockstep_options(test::data_table("exec_power.yaml")));
  exec::Vehicle& v = s.vehicle(1);
  s.advance(3500);
  REQUIRE(v.status().phase == exec::Phase::Test);
  REQUIRE(s.plant().thrusters(1).total_valve_open_seconds() > 0.0);
  s.advance(1200);  // power off at 4.0 s
  REQUIRE_FALSE(v.powered());
  REQUIRE(s.plant().thrusters(1).valve_mask() == 0);
  const double used = s.plant().thrusters(1).total_valve_open_seconds();
  const auto imu_before = s.plant().counters().imu_samples;
  s.advance(1500);
  REQUIRE(s.plant().thrusters(1).total_valve_open_seconds() == used);  // nothing fires while off
  REQUIRE(s.plant().counters().imu_samples > imu_before);             // the hardware still runs
  s.advance(1000);  // power on at 6.0 s: powered, not enabled, no test
  REQUIRE(v.powered());
  REQUIRE(v.status().phase == exec::Phase::Idle);
  REQUIRE(v.status().test == 0);
  s.advance(2500);  // enable at 8.0 s → station keeping
  REQUIRE(v.status().phase == exec::Phase::StationKeeping);
  REQUIRE(v.thrusters_enabled());
}

namespace {

// The smallest hardware a Vehicle can run on: a settable clock, nothing else.
struct ClockOnlyHardware final : hal::Hardware {
  hal::Micros t = 0;
  hal::HardwareListener* listener = nullptr;
  hal::Micros now_us() const override { return t; }
  void set_listener(hal::HardwareListener* l) override { listener = l; }
  void set_valves(const hal::ValveCommand&) override {}
  void request_ir_flash() override {}
  bool radio_send(const hal::RadioPacket&) override { return true; }
};

struct IdleProgram final : exec::ManeuverProgram {
  int maneuver_count(int) const override { return 0; }
  void start(int, int) override {}
  void start_special(Special) override {}
  void step(const sci::ControlInputs&, sci::ControlOutputs&) override {}
};

// A vehicle of id `id` on a bare clock, with the flight model in the ISS volume.
struct BareVehicle {
  VehicleModel model = load_vehicle(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/flight.yaml");
  Testbed testbed = load_testbed(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/testbeds/iss.yaml");
  ClockOnlyHardware hw;
  exec::VehicleSetup setup(int id) {
    exec::VehicleSetup s;
    s.id = id;
    s.model = &model;
    s.testbed = &testbed;
    s.pads = estimation::default_pads_config();
    return s;
  }
};

}  // namespace

TEST_CASE("spheresTime is set to the announced tstampNextIR when the IR flash arrives", "[executive][clock]") {
  BareVehicle bare;
  ClockOnlyHardware& hw = bare.hw;
  IdleProgram program;
  exec::Vehicle v(bare.setup(2), hw, program);
  REQUIRE(hw.listener == &v);
  hw.t = 1200000;  // onboard 1.2 s
  REQUIRE(v.spheres_time() == Approx(1.2));
  // The master announces that its next flash happens at test-bed time 5.000 s …
  exec::Message m;
  m.type = exec::MsgType::NextIrTime;
  m.time_ms = 5000;
  hal::RadioPacket p;
  p.channel = hal::Channel::STS;
  p.from = 1;
  p.to_mask = hal::sphere_mask(2);
  exec::encode(m, p);
  v.on_radio(p);
  v.background_task(1200);
  // … and it arrives at onboard 1.25 s: from now on spheresTime = onboard + 3.75 s.
  hw.t = 1250000;
  v.on_ir(hal::IrEvent{1250000, 1});
  REQUIRE(v.spheres_time() == Approx(5.0));
  hw.t = 2250000;
  REQUIRE(v.spheres_time() == Approx(6.0));
  // A flash without an announcement leaves the clock alone.
  v.on_ir(hal::IrEvent{2250000, 1});
  REQUIRE(v.spheres_time() == Approx(6.0));
}

TEST_CASE("the PADS master flashes at pads.global_rate (default 1 Hz, here 4 Hz)", "[executive][pads]") {
  for (double rate : {1.0, 4.0}) {
    sim::SimOptions o = test::lockstep_options(test::data_table("exec_hold.yaml"));
    if (rate != 1.0) o.overrides.push_back(config::parse_override("pads={global_rate: 4.0}"));
    sim::Simulation s(o);
    s.advance(3000);
    const auto before = s.plant().counters().flashes;
    s.advance(5000);
    REQUIRE(s.plant().counters().flashes - before == Approx(5.0 * rate).margin(1.0));
  }
}

namespace {

// A program whose module sequence asks for another control frequency (ctrl.controlFrequency can
// be changed at any time by the control code, B.2.1).
struct FrequencyProgram final : exec::ManeuverProgram {
  int requested = 25;
  int maneuver_count(int) const override { return 0; }
  void start(int, int) override {}
  void start_special(Special) override {}
  void step(const sci::ControlInputs&, sci::ControlOutputs& out) override { out.control_frequency = requested; }
};

hal::RadioPacket ground_packet(sci::GroundCommandType command) {
  const exec::Message m = exec::ground_message(command, 0, 0);
  hal::RadioPacket p;
  p.channel = hal::Channel::STL;
  p.from = 0;
  p.to_mask = hal::sphere_mask(1);
  exec::encode(m, p);
  return p;
}

}  // namespace

TEST_CASE("the control frequency can be changed at run time, within 1-25 Hz", "[executive][control]") {
  BareVehicle bare;
  FrequencyProgram program;
  exec::Vehicle v(bare.setup(1), bare.hw, program);
  REQUIRE(v.control_period_ms() == 100);  // 10 Hz default
  v.on_radio(ground_packet(sci::GroundCommandType::PowerOn));
  v.on_radio(ground_packet(sci::GroundCommandType::Enable));
  v.background_task(0);  // radio in
  v.control_task(0);     // enable → station keeping; the sequence asks for 25 Hz
  REQUIRE(v.status().phase == exec::Phase::StationKeeping);
  REQUIRE(v.control_period_ms() == 40);
  program.requested = 3;
  v.control_task(40);
  REQUIRE(v.control_period_ms() == 333);
  program.requested = 100;  // out of range: clamped to 25 Hz
  v.control_task(373);
  REQUIRE(v.control_period_ms() == 40);
}

TEST_CASE("sensor data PADS has not taken yet is counted when its ring overflows, IMU and ToF alike", "[executive][rings]") {
  BareVehicle bare;
  ClockOnlyHardware& hw = bare.hw;
  IdleProgram program;
  exec::Vehicle v(bare.setup(1), hw, program);
  hw.t = 1000000;
  // Off, nothing is queued (and nothing is lost).
  for (int i = 0; i < 100; ++i) v.on_imu(hal::ImuSample{hw.t});
  REQUIRE(v.report().imu_dropped == 0);
  v.on_radio(ground_packet(sci::GroundCommandType::PowerOn));
  v.background_task(1000);
  REQUIRE(v.powered());
  // PADS never runs here: the rings fill, then every further item is one more drop.
  const int imu = 100, tof = 10;
  for (int i = 0; i < imu; ++i) {
    hw.t += 1000;
    v.on_imu(hal::ImuSample{hw.t});
  }
  for (int i = 0; i < tof; ++i) {
    hal::TofFrame f;
    f.flash_t_us = hw.t - 1000;  // a flash just before now: a frame the sensor clock places
    v.on_tof(f);
  }
  const exec::VehicleReport r = v.report();
  CHECK(r.imu_dropped == static_cast<std::uint64_t>(imu - 64));  // the IMU ring holds 64 samples
  CHECK(r.tof_dropped == static_cast<std::uint64_t>(tof - 4));   // the ToF ring 4 frames
}
