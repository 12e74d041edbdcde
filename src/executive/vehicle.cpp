// Vehicle: its construction, the hardware listener (the hardware's thread: stamps checked, events
// into rings) and the report. Each task is in its own file: vehicle_propulsion.cpp,
// vehicle_pads.cpp, vehicle_control.cpp, vehicle_background.cpp.
#include "spheres/executive/vehicle.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "spheres/executive/realtime_scheduler.hpp"
#include "spheres/gnc/thruster_mixing.hpp"

namespace spheres::exec {
namespace {

FaultDetectorConfig fault_config(const Testbed& tb) {
  FaultDetectorConfig c;
  c.planar = tb.gravity == GravityMode::Lab;
  if (c.planar) {
    c.extra_mass = tb.table.carriage_mass;
    c.extra_inertia_z = tb.table.carriage_inertia_z;
  }
  return c;
}

}  // namespace

Vehicle::Vehicle(const VehicleSetup& setup, hal::Hardware& hardware, ManeuverProgram& program)
    : setup_(setup),
      hw_(hardware),
      program_(program),
      estimator_(estimation::make_estimator(setup.pads, *setup.model, *setup.testbed, setup.id)),
      fault_detector_(*setup.model, fault_config(*setup.testbed)) {
  sys_.id = setup.id;
  sys_.pads_master = setup.pads_master;
  ctrl_.control_frequency = setup.control_frequency;
  control_frequency_.store(setup.control_frequency);
  ctrl_.shared.participants = setup.participants;
  published_state_.store(setup.initial_estimate);
  const Effectiveness e = gnc::effectiveness(*setup.model, setup.model->thrust, setup.model->center_of_mass);
  for (int j = 0; j < hal::kThrusters; ++j) thruster_torque_[static_cast<std::size_t>(j)] = e.col(j).tail<3>();
  hw_.set_listener(this);
}

Vehicle::~Vehicle() { hw_.set_listener(nullptr); }

double Vehicle::spheres_time() const {
  return static_cast<double>(hw_.now_ms() + sys_.spheres_time_offset_ms.load()) * 1e-3;
}

// ---------------------------------------------------------------------------------------------
// Hardware listener: runs on the hardware's thread; only pushes into rings.

// Every sensor stamp passes the sensor clock watch first (sensor_clock.hpp), powered or not, so a
// jump of the stamping clock is taken out before PADS sees a sample.
void Vehicle::on_imu(const hal::ImuSample& s) {
  hal::ImuSample c = s;
  c.t_us = sensor_clock_.imu(s.t_us, hw_.now_us());
  if (!sys_.powered.load(std::memory_order_relaxed)) return;
  if (!imu_ring_.push(c)) imu_dropped_.fetch_add(1, std::memory_order_relaxed);
  if (pads_wakeup_) pads_wakeup_->post();
}

void Vehicle::on_tof(const hal::TofFrame& f) {
  if (!sys_.powered.load(std::memory_order_relaxed)) return;
  // A frame ends at most the last slot and a flight time after its flash (Fig. 3-2): 1 s is ample.
  hal::TofFrame& c = tof_scratch_;
  c = f;
  if (!sensor_clock_.other(f.flash_t_us, hw_.now_us(), 1000000, c.flash_t_us)) return;
  if (!tof_ring_.push(c)) tof_dropped_.fetch_add(1, std::memory_order_relaxed);
  if (pads_wakeup_) pads_wakeup_->post();
}

void Vehicle::on_ir(const hal::IrEvent& e) {
  hal::Micros t_us = 0;
  if (!sensor_clock_.other(e.t_us, hw_.now_us(), 1000000, t_us)) return;
  // B.2.3: on the IR flash every sphere sets spheresTime to the announced tstampNextIR.
  const std::int64_t announced = sys_.tstamp_next_ir_ms.exchange(-1);
  if (announced >= 0) sys_.spheres_time_offset_ms.store(announced - t_us / 1000);
}

void Vehicle::on_radio(const hal::RadioPacket& p) {
  if (!rx_ring_.push(p)) dropped_rx_.fetch_add(1, std::memory_order_relaxed);  // heard even when off: PowerOn comes this way
}

void Vehicle::set_profile(CpuProfile* profile) {
  profile_ = profile;
  module_times_.fill(0);
  program_.set_module_times(profile ? &module_times_ : nullptr);
}

VehicleReport Vehicle::report() const {
  const VehicleStatus st = status_.load();
  VehicleReport r;
  r.tests_completed = st.tests_completed;
  r.maneuvers_run = st.maneuvers_run;
  r.left_volume = left_volume_.load();
  r.aborted = aborted_.load();
  r.velocity_nulled = st.velocity_nulled;
  r.global_updates = global_updates_.load();
  r.global_rejected = global_rejected_.load();
  r.imu_dropped = imu_dropped_.load();
  r.tof_dropped = tof_dropped_.load();
  r.telemetry_dropped = telemetry_dropped_.load();
  r.reacquisitions = reacquisitions_.load();
  r.gyro_saturated_samples = gyro_saturated_samples_.load();
  r.fault_residual_peak = fault_peak_.load(std::memory_order_relaxed);
  r.lost_control_jobs = lost_control_jobs_.load(std::memory_order_relaxed);
  r.clock_jumps = sensor_clock_.jumps();
  r.clock_correction_us = sensor_clock_.correction_us();
  r.clock_rejected = sensor_clock_.rejected();
  r.radio_received = comm_.received;
  r.radio_malformed = comm_.malformed;
  if (const int f = fault_thruster_.load(std::memory_order_acquire); f != 0) {
    r.thruster_fault.thruster = std::abs(f);
    r.thruster_fault.kind = f > 0 ? ThrusterFaultKind::StuckOpen : ThrusterFaultKind::StuckClosed;
    r.thruster_fault.detected_us = fault_us_.load(std::memory_order_relaxed);
  }
  return r;
}

}  // namespace spheres::exec
