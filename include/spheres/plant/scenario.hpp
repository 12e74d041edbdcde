// What the plant needs to start a run: the testbed with its ultrasound error model and radio
// channels, each sphere's vehicle with its hardware error model, true initial state and thruster
// faults, and the seed of every random draw. Read from the plant-relevant part of a maneuver
// table (docs/DESIGN.md §4: testbed, vehicle, simulation, spheres[].true_initial_state,
// spheres[].faults); the rest of the table is the SCI loader's business. The error models are the
// plant's alone (hardware_model.hpp): flight code reads the same files through core's parsers,
// which skip those sections.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "spheres/config/yaml_node.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/plant/hardware_model.hpp"
#include "spheres/plant/radio.hpp"

namespace spheres::plant {

enum class FaultType { StuckOpen, StuckClosed, Weak };

struct ThrusterFault {
  int thruster = 0;          ///< 1..12
  FaultType type = FaultType::Weak;
  double factor = 1.0;       ///< Weak: force multiplier in [0, 1)
  double at = 0.0;           ///< [s] plant time the fault appears
};

/// Faults of the sensors, the beacons and the radio (a sphere's `faults:` list, beside the
/// thruster faults), each active over [at, until) in plant seconds.
enum class SensorFaultType {
  BeaconDead,     ///< wall beacon `index` (1..) stops pinging: for every sphere
  FaceDead,       ///< receiver face `index` (0.., the vehicle file's order) hears nothing
  AccelBiasStep,  ///< accelerometer `index` (0..2: x, y, z) reads `value` [m/s²] more
  GyroBiasStep,   ///< gyro `index` (0..2) reads `value` [rad/s] more
  RadioLoss,      ///< every packet this sphere sends or should receive is lost
  GyroSaturation, ///< gyro `index` (0..2) clips at ±`value` [rad/s], flagged saturated (a range fault)
  ClockJump,      ///< from `at` on, every sensor time stamp of this sphere is `value` [s] off (permanent)
};
struct SensorFault {
  SensorFaultType type = SensorFaultType::BeaconDead;
  int index = 0;
  double value = 0.0;
  double at = 0.0;
  double until = 1e300;
  bool active(double t) const { return t >= at && t < until; }
};

struct InitialState {
  Vec3 position = Vec3::Zero();           ///< body origin, global [m]
  Vec3 velocity = Vec3::Zero();           ///< global [m/s]
  Quaternion attitude;                    ///< scalar last, global → body
  Vec3 rate = Vec3::Zero();               ///< body [rad/s]
};

struct SphereSetup {
  int id = 1;                 ///< 1..3
  VehicleModel vehicle;       ///< the nominal model (what flight code knows too)
  HardwareModel hardware;     ///< how this unit deviates from it (vehicle file, hardware_model)
  InitialState initial;
  std::vector<ThrusterFault> faults;
  std::vector<SensorFault> sensor_faults;
};

struct PlantScenario {
  std::uint64_t seed = 1;
  /// The test bed as it is: the table's `testbed:`, or `simulation.true_testbed` when given.
  Testbed testbed;
  /// With simulation.true_testbed: the file the flight software uses instead (the table's
  /// `testbed:`); empty when the plant flies the nominal layout itself.
  std::string nominal_testbed_source;
  UltrasoundModel ultrasound;   ///< the test bed's ranging errors (testbed file, ultrasound)
  RadioChannelConfig sts, stl;  ///< testbed file, radio
  std::vector<SphereSetup> spheres;
};

/// Reads testbed + radio (or simulation.true_testbed), vehicle, simulation.seed/gravity and the spheres' true initial states
/// and faults. Rejects beacons outside the volume, spheres starting in a wall or in each other,
/// unknown fault types, and so on, naming the key.
/// `docs`, when given, has the files parsed once per run (config/documents.hpp).
PlantScenario parse_plant_scenario(const config::Node& root, config::Documents* docs = nullptr);
PlantScenario load_plant_scenario(const std::string& path);

/// Loads a testbed file with its plant-only sections: sc.testbed (core's parse_testbed), then
/// sc.ultrasound and sc.sts / sc.stl (both sections required here).
void load_plant_testbed(const std::string& path, PlantScenario& sc, config::Documents* docs = nullptr);

/// Loads a vehicle file with its plant-only section: s.vehicle (core's parse_vehicle), then
/// s.hardware (hardware_model, required here).
void load_plant_vehicle(const std::string& path, SphereSetup& s, config::Documents* docs = nullptr);

}  // namespace spheres::plant
