// A maneuver table (config/tests/*.yaml, docs/DESIGN.md §4) loaded into an immutable plan.
//
// load_table() checks everything before anything flies: the table's structure (an unknown key
// anywhere is an error), `repeat` expansion, ${...} expressions (evaluated at load time with
// muparser), module names and parameters against the registry's declarations, maneuver
// references (number, name or `next`), sphere references, the sequence rules of 4.3, and the
// plugins named under `plugins:` (only from the allowed directories of plugin_policy.hpp; loaded
// through the PluginLoader, or with PluginMode::Inspect only read as files). Every module is
// instantiated once to let its factory reject bad combinations. Every problem is a config::ConfigError
// "file:line:column: key.path: message".
//
// Keys owned by other loaders pass through untouched: testbed, vehicle, simulation, pads at the
// top level and true_initial_state, faults, vehicle in a sphere (the plant and PADS loaders
// check them; `sphere_sim validate` runs all loaders).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "spheres/config/yaml_node.hpp"
#include "spheres/sci/params.hpp"
#include "spheres/sci/registry.hpp"

namespace spheres::sci {

class PluginLoader;


/// One entry of a module sequence, with its parameters resolved.
struct ModuleSpec {
  std::string name;
  ModuleKind kind = ModuleKind::Command;
  ParamValues params;
  config::Location location;
  /// The registry entry (keeps a plugin loaded). Null only in a plan read with
  /// PluginMode::Inspect, for a name no loaded registry entry has: a plugin's module, unchecked.
  std::shared_ptr<const ModuleInfo> info;
};

struct ManeuverPlan {
  int number = 0;  ///< 1..N within its test, after repeat expansion (ctrl.maneuverNum)
  std::string name;
  config::Location location;
  std::vector<std::pair<std::string, double>> bindings;  ///< repeat variables in effect
  std::vector<ModuleSpec> modules;                       ///< the module sequence, in order
};

struct TestPlan {
  int number = 0;  ///< 1..200
  config::Location location;
  std::vector<ManeuverPlan> maneuvers;  ///< maneuvers[k-1] is maneuver k
  const ManeuverPlan* maneuver(int k) const {
    return k >= 1 && k <= static_cast<int>(maneuvers.size()) ? &maneuvers[static_cast<std::size_t>(k - 1)] : nullptr;
  }
};

/// init_pos/vel/quat/rate and ctrl.controlFrequency of init_gsp() (4.4.1).
struct InitPlan {
  std::optional<Vec3> position;
  config::Location position_location;  ///< where `position` is written (for check_plan's error)
  std::string position_key;            ///< its key path, "spheres[0].init.position"
  std::optional<Vec3> velocity;
  std::optional<spheres::Quaternion> attitude;
  std::optional<Vec3> rate;
  int control_frequency = kDefaultControlFrequency;  ///< [Hz] 1..25
};

struct SpherePlan {
  int id = 1;
  bool pads_master = false;
  InitPlan init;
  std::vector<TestPlan> tests;  ///< in table order
  const TestPlan* test(int number) const {
    for (const TestPlan& t : tests)
      if (t.number == number) return &t;
    return nullptr;
  }
};

/// The control panel's commands (5.2.5): the table's ground: section, the radio's Ground message
/// (its byte on the wire, so the order is fixed) and the vehicle's housekeeping events.
enum class GroundCommandType : std::uint8_t { PowerOn, Enable, BeginTest, Abort, PowerOff };
const char* ground_command_name(GroundCommandType c);

/// A control-panel command at a test-bed time (4.2.4, docs/DESIGN.md §7).
struct GroundCommand {
  double at = 0.0;  ///< [s]
  GroundCommandType cmd = GroundCommandType::PowerOn;
  int test = 0;     ///< BeginTest only
  config::Location location;
};

namespace table {
class TableLoader;  // src/gnc/table_loader.hpp
}

/// The immutable result of loading a table.
class Plan {
 public:
  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }  ///< the table file
  const std::vector<std::string>& plugins() const { return plugins_; }  ///< resolved paths
  const std::vector<GroundCommand>& ground() const { return ground_; }
  const config::Location& ground_location() const { return ground_location_; }  ///< `ground:` (or the file)
  const std::vector<SpherePlan>& spheres() const { return spheres_; }
  const SpherePlan* sphere(int id) const {
    for (const SpherePlan& s : spheres_)
      if (s.id == id) return &s;
    return nullptr;
  }
  std::uint8_t participants() const;  ///< bit k: sphere k is in the table
  int pads_master() const;            ///< id of the sphere with pads_master
  /// Sequence entries naming a module no registry entry has, in a plan read with
  /// PluginMode::Inspect (presumably a plugin's; their parameters are not checked). Such a plan
  /// cannot fly: a ManeuverRunner refuses it.
  int unchecked_modules() const { return unchecked_modules_; }

 private:
  friend class table::TableLoader;
  std::string name_, source_;
  std::vector<std::string> plugins_;
  std::vector<GroundCommand> ground_;
  config::Location ground_location_;
  std::vector<SpherePlan> spheres_;
  int unchecked_modules_ = 0;
};

/// What the table loader does with the plugins a table names (after checking their paths).
enum class PluginMode {
  Load,     ///< open them (their code runs) and check their modules like built-ins
  Inspect,  ///< only read the files (ELF, entry symbol): no plugin code runs, and a module name
            ///< the registry does not know is taken as a plugin's, unchecked (`sphere_sim validate`)
};

/// Loads and checks a maneuver table; throws config::ConfigError (also for whatever a plugin's
/// entry point or a module factory throws, located at its table entry).
Plan load_table(const std::string& path, Registry& registry, PluginLoader& plugins,
                PluginMode mode = PluginMode::Load);
/// The same on an already parsed document (its file name is used for plugin paths).
Plan parse_table(const config::Node& root, Registry& registry, PluginLoader& plugins,
                 PluginMode mode = PluginMode::Load);

/// Builds checked ParamValues for `info` from name → numbers (declaration defaults fill the
/// rest), by the same rules per parameter type as a table's. Throws std::invalid_argument naming
/// the module and parameter.
ParamValues make_params(const ModuleInfo& info,
                        const std::vector<std::pair<std::string, std::vector<double>>>& given);

/// A parameter value as the table would write it, with its unit: "[1, 1, 1] m", "next".
std::string format_param(const ParamValue& v, const ParamDecl* decl);
/// The expanded plan as text: per sphere, test → numbered maneuvers → module sequence with
/// resolved parameters (what `sphere_sim validate` prints).
std::string describe(const Plan& plan);

}  // namespace spheres::sci
