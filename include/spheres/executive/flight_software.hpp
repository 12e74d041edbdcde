// The flight side of a maneuver table, assembled in one place (docs/DESIGN.md §7; one of the HIL's seams):
// what the spheres' flight computers know — the nominal vehicle and test bed, the PADS
// configuration, the SCI plan with its plugins and module registry — and the flight software
// built from it for one sphere (its maneuver program and Vehicle setup). `sphere_sim` builds one
// for the whole table; `sphere_exec` builds one and flies a single sphere of it. It reads nothing
// of the plant's scenario (true initial states, faults, seeds, the hardware's error models).
//
// Start-up only: everything here allocates; the Vehicle built from a setup does not after start.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "spheres/config/yaml_node.hpp"
#include "spheres/estimation/pads_config.hpp"
#include "spheres/executive/sci_program.hpp"
#include "spheres/executive/vehicle.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plan_checks.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/registry.hpp"

namespace spheres::exec {

/// The room and vehicle of every sphere of `table` as its flight software knows them (the
/// nominal test bed and vehicles), for sci::check_plan.
std::map<int, sci::SphereWorld> flight_worlds(const config::Node& table);

class FlightSoftware {
 public:
  /// Loads and checks the flight side of `table`, the plan against the room and the vehicles too
  /// (sci::check_plan); throws config::ConfigError, sci::PluginError. The files it names come from
  /// `docs` when given (parsed once per run, config/documents.hpp).
  explicit FlightSoftware(const config::Node& table, config::Documents* docs = nullptr);
  /// Starts parsing the files `table` names (test bed, vehicles, PADS bias table) ahead, on threads
  /// of their own, while the caller goes on reading the table. Never throws: a name that does not
  /// resolve is left for the constructor to report, in its order.
  static void prefetch(const config::Node& table, config::Documents& docs);
  FlightSoftware(const FlightSoftware&) = delete;
  FlightSoftware& operator=(const FlightSoftware&) = delete;

  const sci::Plan& plan() const { return *plan_; }
  const sci::Registry& registry() const { return registry_; }
  estimation::PadsConfig& pads() { return pads_; }  ///< adjustable before setup() (e.g. a filter override)
  const estimation::PadsConfig& pads() const { return pads_; }
  const Testbed& testbed() const { return testbed_; }         ///< the nominal layout, as taped
  const VehicleModel& vehicle(int sphere_id) const;           ///< the nominal vehicle of a sphere
  std::vector<int> sphere_ids() const;                        ///< in table order

  /// The Vehicle setup of one sphere: id, PADS master, control frequency, IR flash period,
  /// participants, the initial estimate from the table's `init` (never the truth), the models.
  /// The models it points to live as long as this object.
  VehicleSetup setup(int sphere_id) const;
  /// The sphere's maneuvers plus the housekeeping maneuvers (B.3.6).
  std::unique_ptr<SciProgram> make_program(int sphere_id) const;
  /// Tests the ground script begins for this sphere (the ones it has maneuvers for).
  int tests_expected(int sphere_id) const;

 private:
  const sci::SpherePlan& sphere(int id) const;

  // Order matters: the plugin libraries outlive the registry, the plan and every module instance.
  sci::PluginLoader plugins_;
  sci::Registry registry_;
  std::unique_ptr<sci::Plan> plan_;
  estimation::PadsConfig pads_;
  Testbed testbed_;
  std::map<int, VehicleModel> vehicles_;
};

}  // namespace spheres::exec
