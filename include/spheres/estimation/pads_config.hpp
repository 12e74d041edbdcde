// PADS configuration (Ch. 3; docs/DESIGN.md §5): which filter, the logic-filter tolerances of the 12 steps
// of Section 3.5, the noise models of both filters and the range-bias table. Every value is SI
// (angles in rad). Read from a maneuver table's top-level `pads:` map with strict keys.
#pragma once

#include <string>

#include "spheres/config/yaml_node.hpp"
#include "spheres/estimation/bias_table.hpp"
#include "spheres/estimation/propagation.hpp"

namespace spheres::estimation {

enum class FilterKind { Thesis, Mekf };

const char* filter_name(FilterKind kind);  ///< "thesis" | "mekf"

/// Steps 2–10 of Section 3.5: the logic filters and the memoryless solutions. The thesis filter runs
/// all of them on every global update; the MEKF runs them to acquire (and re-acquire) its state.
struct LogicConfig {
  double range_min = 0.20;                 ///< step 2 [m] ("between 20 cm and 290 cm")
  double range_max = 2.90;                 ///< step 2 [m]
  int min_receivers = 3;                   ///< step 3
  double max_direction_residual = 0.010;   ///< step 4, four receivers: rms residual of the plane fit [m]
  double max_receiver_angle = 1.0471975511965976;   ///< step 5: φ ≤ 60° [rad]
  double expected_range_tolerance = 0.10;  ///< step 6 [m]
  double jump_tolerance = 0.10;            ///< step 7 [m], grows by max_speed per second since the last one
  double max_speed = 0.20;                 ///< step 7 [m/s]
  int jump_reset_count = 3;                ///< step 7: after this many aborts in a row the new estimate is trusted
  double max_transmitter_angle = 0.7853981633974483;  ///< step 9: ψ < 45° [rad]
  double eigenvalue_gap = 0.02;            ///< step 10: reject when λ_max − λ_2 < gap · λ0 (Eq. 3.27)
};

/// The reference's filter (3.4): position/velocity EKF, memoryless q-method attitude. Defaults are
/// the reference's laboratory values converted from its centimetres: Q = I (Eq. 3.57),
/// P(0) = I (3.4.2), R = 25 I (Eq. 3.70) in cm² → m².
struct ThesisConfig {
  double q_position = 1e-4;      ///< Q position block [m²/s]
  double q_velocity = 1e-4;      ///< Q velocity block [m²/s³]
  double p0_position = 1e-4;     ///< P(0) position block [m²]
  double p0_velocity = 1e-4;     ///< P(0) velocity block [m²/s²]
  double range_variance = 2.5e-3;  ///< R diagonal [m²]
  /// Re-acquisition (not in the reference): after this many global updates in a row that
  /// heard at least three wall beacons but yielded no position update (steps 6–7 or 12 rejected
  /// everything: the estimate no longer explains the ranges), restart from the memoryless fix as an
  /// acquisition does. Three: the step-7 jump check's own reset count, and at 1 Hz 3 s of blindness.
  int reacquire_after = 3;
};

/// The multiplicative EKF (Sections 3.5.1 and 6.3): attitude error and gyro/accelerometer biases in
/// the state, ranges used one transmitter at a time, tightly coupled with the receiver lever arms.
struct MekfConfig {
  double range_sigma = 0.0025;         ///< 1σ of a bias-corrected range [m]
  double max_receiver_angle = 1.3089969389957472;     ///< predicted φ beyond which a range is unused [rad] (75°)
  double max_transmitter_angle = 1.3962634015954636;  ///< predicted ψ limit [rad] (80°)
  double gyro_noise = 5e-4;            ///< angle random walk [rad/√s]
  double gyro_bias_walk = 5e-5;        ///< [rad/s/√s]
  double accel_noise = 1e-4;           ///< velocity random walk [m/s/√s]
  double thrust_sampling = 1.0;        ///< relative 1σ of a sample's velocity increment while thrusting
  double thrust_threshold = 5e-3;      ///< [m/s²] acceleration above which thrusters are taken to fire
  double accel_bias_walk = 2e-5;       ///< [m/s²/√s]
  double sigma0_position = 0.05;       ///< 1σ after acquisition [m]
  double sigma0_velocity = 0.05;       ///< [m/s]
  double sigma0_attitude = 0.10;       ///< [rad]
  double sigma0_gyro_bias = 0.005;     ///< [rad/s]
  double sigma0_accel_bias = 0.002;    ///< [m/s²]
  double range_gate_sigma = 5.0;       ///< a single range is rejected when |innovation| > gate · √S
  double transmitter_gate_probability = 0.999;  ///< χ² quantile for one transmitter's batch of ranges
  bool inter_sphere = true;            ///< use ranges from the other spheres' transmitters (6.3)
  double peer_sigma = 0.005;           ///< 1σ of a peer's shared transmitter position [m]
  int reacquire_after = 4;             ///< unusable updates in a row → re-acquire
  /// An update that heard ≥ 3 wall beacons is unusable when it used less than this fraction of
  /// their ranges (every transmitter rejected, or a false minimum that fits only a few).
  double reacquire_min_used = 0.5;
};

struct PadsConfig {
  FilterKind filter = FilterKind::Thesis;
  /// Position and attitude come from the first global update that yields a memoryless solution
  /// (steps 1–10); the state given to initialize() only seeds it. false: trust initialize().
  bool acquire = true;
  /// Global updates per second requested by the PADS master (3.2.2: 0–8 Hz, default 1 Hz);
  /// the executive flashes the IR every 1/global_rate s. 0: no global updates.
  double global_rate = 1.0;
  LogicConfig logic;
  ThesisConfig thesis;
  MekfConfig mekf;
  SaturationConfig saturation;    ///< the rate model while a gyro is saturated (both filters)
  BiasTable bias_table;           ///< step 11 (empty: no correction)
  std::string bias_table_source;  ///< the file it came from
};

/// Code defaults plus the shipped bias table config/pads/bias_table.yaml (throws config::ConfigError
/// when that file cannot be read).
/// `docs`, when given, has the files parsed once per run (config/documents.hpp).
PadsConfig default_pads_config(config::Documents* docs = nullptr);

/// The maneuver table's top-level `pads:` map, e.g. {filter: mekf, mekf: {range_sigma: 0.004}}.
/// Keys: filter, acquire, global_rate, bias_table (a name under config/pads, a path relative to the
/// table's folder, or `none`), logic, thesis, mekf, saturation. Unknown keys, wrong types and out-of-range values are
/// config::ConfigError with file:line:column and key path. Missing keys keep their defaults.
PadsConfig parse_pads_config(const config::Node& pads, config::Documents* docs = nullptr);
/// The bias table file parse_pads_config (`pads` given) or default_pads_config (null) would read;
/// empty for `bias_table: none`. Throws what they would throw for a bad name.
std::string pads_bias_table_path(const config::Node* pads);

}  // namespace spheres::estimation
