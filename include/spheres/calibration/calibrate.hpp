// Offline beacon calibration (docs/DESIGN.md §8; src/estimation/calibration/README.md): a batch smoother
// in Ceres over a survey's raw logs. Unknowns: the five beacon positions, a timing offset per
// beacon, the speed of sound, and each sphere's trajectory (position, velocity and attitude at
// every IR flash, tied flash to flash by its IMU, with a gyro and an accelerometer bias). Every
// time of flight is one residual (Eqs. 3.59–3.61 with the receiver's motion during the flight),
// under a robust loss whose scale comes from the range noise. The gauge (the layout's centroid and
// orientation) is held to the nominal one; the scale is anchored by the air temperature or by
// measured beacon-to-beacon distances.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "spheres/calibration/survey.hpp"
#include "spheres/estimation/bias_table.hpp"
#include "spheres/math/types.hpp"

namespace spheres::calibration {

enum class Loss { None, Huber, Cauchy };
const char* loss_name(Loss l);

/// One measured beacon-to-beacon distance (a tape or laser measure), anchoring the scale.
struct KnownDistance {
  int a = 0, b = 0;       ///< beacon ids
  double distance = 0.0;  ///< [m]
  double sigma = 0.001;   ///< [m] 1σ
};

struct CalibrationOptions {
  Loss loss = Loss::Huber;
  double loss_scale = 3.0;       ///< the loss turns robust beyond this many range sigmas
  double range_sigma = 0.002;    ///< [m] 1σ of one time of flight times c (the ranging noise)
  /// Residuals beyond this many sigmas after the first pass are dropped as echoes (0: keep all;
  /// not applied with Loss::None, which is plain least squares).
  double outlier_sigmas = 8.0;
  /// Scale anchor: the air temperature [°C] (default: the logs' air_temperature_c). With
  /// temperature_sigma_c = 0 the speed of sound is held at c(T); > 0 makes c an unknown with a
  /// prior of that 1σ [°C]. Measured distances (below) leave c free.
  std::optional<double> temperature_c;
  double temperature_sigma_c = 0.0;
  std::vector<KnownDistance> distances;
  bool imu = true;               ///< tie the flashes together with the IMU (else: independent poses)
  double gyro_noise = 5e-4;      ///< [rad/√s] angle random walk
  double accel_noise = 1e-4;     ///< [m/s/√s] velocity random walk
  double accel_model_sigma = 2e-4;  ///< [m/s²] what the IMU tie's motion model misses (bias walk, lever arms)
  double gauge_sigma = 1e-6;     ///< [m] how hard the centroid and orientation are held
  /// Regularising priors that keep the problem full rank when the survey cannot observe the
  /// layout; they are so weak that an observed beacon does not feel them (1σ 1 m, 1 ms).
  double beacon_prior_sigma = 1.0;
  double offset_prior_sigma = 1e-3;
  /// A beacon whose position 1σ (largest axis) exceeds this is reported unobservable: the survey
  /// places it no better than a tape measure would (the regularising priors bound the rest).
  double unobservable_sigma = 0.01;
  int max_iterations = 50;
  int threads = 2;
  estimation::BiasTable bias_table;  ///< the flight software's range-bias table (Section 3.5 step 11)
  bool covariance = true;
  std::function<void(const std::string&)> progress;  ///< one line per solver iteration
};

struct BeaconResult {
  int id = 0;
  Vec3 nominal = Vec3::Zero();
  Vec3 calibrated = Vec3::Zero();
  double timing_offset = 0.0;        ///< [s]
  double timing_offset_sigma = 0.0;  ///< [s]
  Mat3 covariance = Mat3::Zero();    ///< [m²]
  double sigma = 0.0;                ///< [m] largest-axis 1σ
  std::size_t receptions = 0;        ///< residuals of this beacon in the final pass
  bool observable = true;
};

/// One solver pass (the second re-linearises the bias table and drops echoes).
struct PassFigures {
  int iterations = 0;
  double seconds = 0.0;
  double initial_cost = 0.0, final_cost = 0.0;
  std::string termination;
};

struct CalibrationResult {
  bool ok = false;                   ///< converged and observable
  std::vector<BeaconResult> beacons;
  double speed_of_sound = 0.0, speed_of_sound_sigma = 0.0;  ///< [m/s]
  double anchor_temperature_c = 0.0;
  Vec3 gyro_bias = Vec3::Zero();     ///< of the first sphere [rad/s]
  Vec3 accel_bias = Vec3::Zero();
  // Problem size and speed
  std::size_t flashes = 0, receptions = 0, residual_blocks = 0, parameter_blocks = 0, parameters = 0;
  std::size_t outliers = 0;          ///< receptions dropped as echoes
  std::vector<PassFigures> passes;
  double solve_seconds = 0.0, covariance_seconds = 0.0, total_seconds = 0.0;
  double ms_per_iteration = 0.0;
  // Range residuals [m] with the nominal layout and the initial trajectory, and at the solution
  std::vector<double> residuals_before, residuals_after;
  double rms_before = 0.0, rms_after = 0.0;  ///< [m] of the inliers
  std::vector<int> unobservable;     ///< beacon ids
  std::string message;               ///< why not ok, when not
  /// The smoothed trajectory of each sphere at its flashes: t_us, position, attitude (scalar last).
  struct Pose {
    int sphere = 0;
    hal::Micros t_us = 0;
    Vec3 position = Vec3::Zero();
    Vec4 attitude = Vec4(0, 0, 0, 1);
  };
  std::vector<Pose> trajectory;
};

/// Solves the survey. Never throws for an unobservable survey: `ok` is false, `unobservable`
/// names the beacons and `message` says why. Throws std::invalid_argument for options that make
/// no sense (no scale anchor, a known distance naming an unknown beacon).
CalibrationResult calibrate(const Survey& survey, const CalibrationOptions& options);

}  // namespace spheres::calibration
