// What the plant needs to start a run: the testbed, each sphere's vehicle and true initial state,
// thruster faults, and the seed of every random draw. Read from the plant-relevant part of a
// maneuver table (DESIGN.md §4: testbed, vehicle, simulation, spheres[].true_initial_state,
// spheres[].faults); the rest of the table is the SCI loader's business.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "spheres/config/yaml_node.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/plant/radio.hpp"

namespace spheres::plant {

enum class FaultType { StuckOpen, StuckClosed, Weak };

struct ThrusterFault {
  int thruster = 0;          ///< 1..12
  FaultType type = FaultType::Weak;
  double factor = 1.0;       ///< Weak: force multiplier in [0, 1)
  double at = 0.0;           ///< [s] plant time the fault appears
};

struct InitialState {
  Vec3 position = Vec3::Zero();           ///< body origin, global [m]
  Vec3 velocity = Vec3::Zero();           ///< global [m/s]
  Quaternion attitude;                    ///< scalar last, global → body
  Vec3 rate = Vec3::Zero();               ///< body [rad/s]
};

struct SphereSetup {
  int id = 1;                 ///< 1..3
  VehicleModel vehicle;
  InitialState initial;
  std::vector<ThrusterFault> faults;
};

struct PlantScenario {
  std::uint64_t seed = 1;
  Testbed testbed;
  RadioChannelConfig sts, stl;
  std::vector<SphereSetup> spheres;
};

/// Keys of a maneuver table's top level and of each sphere entry that belong to other parts of
/// the system; the plant reader lets them through (their own loaders check them).
extern const std::vector<std::string> kTableTopLevelKeys;
extern const std::vector<std::string> kTableSphereKeys;

/// Reads testbed + radio, vehicle, simulation.seed/gravity and the spheres' true initial states
/// and faults. Rejects beacons outside the volume, spheres starting in a wall or in each other,
/// unknown fault types, and so on, naming the key.
PlantScenario parse_plant_scenario(const config::Node& root);
PlantScenario load_plant_scenario(const std::string& path);

/// Loads a testbed file including its radio section.
void load_testbed_with_radio(const std::string& path, Testbed& testbed, RadioChannelConfig& sts,
                             RadioChannelConfig& stl);

}  // namespace spheres::plant
