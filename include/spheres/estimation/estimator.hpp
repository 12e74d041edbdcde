// PADS state estimation (Ch. 3; docs/DESIGN.md §5): the interface the executive drives. The PADS task
// calls propagate() with every IMU sample; the background task calls update() with the times of
// flight of each IR flash. Two implementations, chosen by `pads: {filter: thesis | mekf}`:
//   thesis — the reference's algorithm path (Section 3.5): logic filters, memoryless q-method
//            attitude, EKF on position and velocity (Eqs. 3.37–3.39);
//   mekf   — a multiplicative EKF with attitude error and gyro/accelerometer biases in the state,
//            the ranges used directly one transmitter at a time (Sections 3.5.1 and 6.3).
// Real time: after construction propagate(), update(), set_peer_state() and
// set_commanded_torque() never allocate, throw or touch strings.
#pragma once

#include <cstdint>
#include <memory>

#include "spheres/estimation/pads_config.hpp"
#include "spheres/hal/types.hpp"
#include "spheres/model/state.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::estimation {

enum class UpdateStatus : std::uint8_t {
  Ok,              ///< the state was corrected
  Acquired,        ///< position and attitude were (re)initialised from this update's memoryless solution
  NoMeasurements,  ///< nothing usable survived the logic filters
  JumpRejected,    ///< step 7: the rough position moved too far since the last one
  NotAcquired,     ///< no state yet and no memoryless solution from this frame
  Rejected,        ///< every transmitter failed its χ² gate (mekf) or the EKF update failed
};

const char* status_name(UpdateStatus s);

struct UpdateReport {
  bool accepted = false;         ///< position (and perhaps attitude) corrected
  int ranges_used = 0;           ///< ranges that entered the Kalman update
  int ranges_rejected = 0;       ///< valid times of flight discarded by a logic filter or a gate
  bool attitude_updated = false;
  UpdateStatus status = UpdateStatus::NoMeasurements;
  int ranges_received = 0;       ///< valid times of flight in the frame (transmitters the filter reads)
  int vectors_used = 0;          ///< direction vectors in the q-method (thesis, or acquisition)
  int inter_sphere_used = 0;     ///< ranges from other spheres' transmitters (mekf)
  int transmitters_rejected = 0; ///< transmitters whose batch failed the χ² gate (mekf)
  double eigenvalue_gap = 0.0;   ///< (λ_max − λ_2) / λ0 of the q-method, when run
};

class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual const char* name() const = 0;                         ///< "thesis" | "mekf"
  virtual void initialize(const State& s, hal::Micros t_us) = 0;
  virtual void propagate(const hal::ImuSample& imu) = 0;        ///< PADS task, each IMU sample (Eqs. 3.53–3.58)
  virtual UpdateReport update(const hal::TofFrame& frame) = 0;  ///< global update after each IR flash
  virtual void set_peer_state(int sphere_id, const State& s) = 0;  ///< other spheres' shared states
  virtual const State& state() const = 0;
  virtual hal::Micros time_us() const = 0;
  virtual Mat3 position_covariance() const = 0;
  /// Whether position and attitude have been acquired (always true with acquire = false, until a
  /// re-acquisition starts).
  virtual bool acquired() const = 0;
  /// Whether it lost an estimate it had (re-acquiring; lost_estimate.hpp): the position is held,
  /// and the vehicle holds its thrusters, until it acquires again.
  virtual bool lost() const = 0;
  /// The body-frame torque [N m] the control task commands the thrusters to produce in the current
  /// control period (zero while they are idle or disabled); the PADS task calls it before
  /// propagate(). While a gyro is saturated the rate about its axis comes from Euler's equations
  /// (Eqs. 3.44–3.47) driven by it; each axis is limited to what the thrusters can produce.
  virtual void set_commanded_torque(const Vec3& torque_body_nm) = 0;
  /// Whether the last IMU sample propagated had a saturated gyro (hal::ImuSample::gyro_saturated,
  /// or a reading at the gyro range).
  virtual bool gyro_saturated() const = 0;
  /// How many times the filter lost its estimate and restarted from the memoryless fix of steps
  /// 1–10 (the initial acquisition is not counted), since construction.
  virtual std::uint64_t reacquisitions() const = 0;
};

/// Throws std::invalid_argument for a sphere id outside 1..3 or a vehicle without receiver faces.
std::unique_ptr<Estimator> make_estimator(const PadsConfig& config, const VehicleModel& vehicle, const Testbed& testbed,
                                          int sphere_id);

}  // namespace spheres::estimation
