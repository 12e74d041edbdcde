// How the simulated hardware deviates from the nominal models that flight code knows: the error
// model of one unit's thrusters and IMU (a vehicle file's `hardware_model:` section) and that of
// the test bed's ultrasound ranging (a testbed file's `ultrasound:` section). Plant only: flight
// code must not see them (it would be cheating: the estimator does not know its sensor's actual
// bias), so they live here and not in spheres/model/ — core's vehicle and testbed parsers accept
// these sections as known keys and skip them.
#pragma once

#include "spheres/config/yaml_node.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::plant {

/// How one real unit deviates from the nominal vehicle model (vehicle file, `hardware_model:`).
struct HardwareModel {
  double thrust_scatter = 0.0;      ///< 1σ relative force error per thruster, drawn once per run
  double valve_fall_time = 0.0;     ///< [s] force decay after a valve closes
  double imu_sample_rate = 100.0;   ///< [Hz] rate the IMU actually samples at
  double accel_noise = 0.0;         ///< [m/s²] 1σ white noise per sample
  double accel_bias = 0.0;          ///< [m/s²] 1σ of the turn-on bias
  double accel_bias_walk = 0.0;     ///< [m/s²/√s] bias random walk
  double gyro_noise = 0.0;          ///< [rad/s] 1σ white noise per sample
  double gyro_bias = 0.0;           ///< [rad/s] 1σ of the turn-on bias
  double gyro_bias_walk = 0.0;      ///< [rad/s/√s] bias random walk
};

/// How the ultrasound ranging deviates from geometry (Section 3.3.2; testbed file, `ultrasound:`).
struct UltrasoundModel {
  double range_noise = 0.0;            ///< [m] 1σ white noise per reception
  double bias_receiver_60deg = 0.0;    ///< [m] range bias at receiver angle φ = 60°, ∝ (1 − cos φ)
  double bias_transmitter_45deg = 0.0; ///< [m] range bias at transmitter angle ψ = 45°, ∝ (1 − cos ψ)
  double bias_per_meter = 0.0;         ///< [m/m] range-proportional bias
  double echo_rate = 0.0;              ///< fraction of receptions replaced by a late echo
  double echo_extra_min = 0.0;         ///< [m] extra path of an echo, uniform in [min, max]
  double echo_extra_max = 0.0;
  double receiver_cone = 0.0;          ///< [rad] receivers hear nothing beyond this angle φ
  double transmitter_cone = 0.0;       ///< [rad] transmitters reach nothing beyond this angle ψ
};

/// Reads the `hardware_model:` section (required) of a vehicle document `root`. `nominal` is the
/// same document as core read it (spheres::parse_vehicle): imu_sample_rate may not exceed its
/// imu.max_sample_rate. Errors are located (file, line, column, key path `hardware_model.…`).
HardwareModel parse_hardware_model(const config::Node& root, const VehicleModel& nominal);

/// Reads the `ultrasound:` section (required) of a testbed document `root`.
UltrasoundModel parse_ultrasound_model(const config::Node& root);

}  // namespace spheres::plant
