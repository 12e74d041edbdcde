// The module registry: every module type a maneuver table can name, with its kind, parameter
// declarations and factory. Built-ins are added by register_builtin_modules(); plugins add theirs
// through the C entry point of plugin.hpp. No static registration objects: a program builds its
// registry explicitly, so two registries (e.g. three spheres in one process) never interfere.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "spheres/sci/module.hpp"
#include "spheres/sci/params.hpp"

namespace spheres::sci {

using ModuleFactory = std::function<std::unique_ptr<Module>(const ParamValues&)>;

/// What a module's plan check knows besides its parameters: the room, the vehicle and the
/// sphere's control period. Filled by sci::check_plan (plan_checks.hpp) before anything flies.
struct PlanCheckContext {
  int sphere = 0;               ///< the sphere flying the module
  double control_period = 0.0;  ///< [s] the sphere's control period (init control_frequency)
  Vec3 volume_min = Vec3::Constant(-1e300);  ///< the test volume, global frame [m]
  Vec3 volume_max = Vec3::Constant(1e300);
  double radius = 0.0;          ///< the sphere's shell radius [m]: its centre keeps this off a wall
  bool planar = false;          ///< on the lab table: z is the air bearing's, not flown
  std::uint8_t state_senders = 0;  ///< bit k: sphere k sends its state to this one somewhere in its plan

  /// "" when a sphere centred at `p` fits in the test volume, else why not.
  std::string outside(const Vec3& p) const {
    static const char* const kAxis[] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
      if (planar && k == 2) continue;
      const double lo = volume_min[k] + radius, hi = volume_max[k] - radius;
      if (!(p[k] >= lo && p[k] <= hi))
        return std::string(kAxis[k]) + " = " + std::to_string(p[k]) + " m is outside the test volume (the centre of a sphere of radius " +
               std::to_string(radius) + " m stays within [" + std::to_string(lo) + ", " + std::to_string(hi) + "] m)";
    }
    return "";
  }
  bool hears_state_from(int other) const { return other >= 0 && other < 8 && ((state_senders >> other) & 1u) != 0; }
};
/// A module's checks against the world: "" when fine, else what is wrong (the loader adds the
/// module's table location). For parameters that are each in range but cannot be flown here.
using PlanCheck = std::function<std::string(const ParamValues&, const PlanCheckContext&)>;

struct ModuleInfo {
  /// The plugin library this came from (null for built-ins). Declared first so it is destroyed
  /// last: every copy of the factory and every module made from it keeps the code mapped.
  std::shared_ptr<void> library;
  std::string name;  ///< the table's name for it: lower case, digits and '_'
  ModuleKind kind = ModuleKind::Command;
  std::string doc;   ///< one line
  std::vector<ParamDecl> params;
  /// Builds an instance from checked parameters; may throw std::exception for combinations of
  /// values that are individually in range but not together (reported at the table location).
  ModuleFactory factory;
  /// What the module may write (WriteBits). 0 = everything its kind allows; a multi-type module
  /// should declare what it really writes (thrusters_timed: on-times only), so that validation
  /// mode and the table checks know.
  unsigned writes = 0;
  /// Must follow a module that can terminate (goto_maneuver, delay_termination, wait_for_all:
  /// "must appear in the module sequence after the terminator module", 4.3.6).
  bool after_terminator = false;
  /// Optional: refuses parameters this room, vehicle or control period cannot fly (a target
  /// outside the volume, a period shorter than a control step). Built-ins have them; plugins may.
  PlanCheck check;
  /// Sends this sphere's state to the spheres of its sphere_list parameter "to" (the reference's
  /// telemetry data sharing, 4.4.2): what a follower's leader must have.
  bool shares_state = false;
  std::string origin;  ///< "built-in" or the plugin file (filled by the registry)

  unsigned effective_writes() const { return writes ? (writes & allowed_writes(kind)) : allowed_writes(kind); }
  bool can_terminate() const { return (effective_writes() & kWriteTermination) && kind != ModuleKind::FlowControl; }
};

/// A module instance together with the registry entry that keeps its code loaded. Members are
/// destroyed in reverse order: the module first, then (possibly) the plugin library. A module
/// made by calling a factory directly does not keep a plugin loaded; use instantiate().
struct ModuleInstance {
  std::shared_ptr<const ModuleInfo> info;
  std::unique_ptr<Module> module;

  ModuleInstance() = default;
  ModuleInstance(ModuleInstance&&) noexcept = default;
  ModuleInstance& operator=(ModuleInstance&& other) noexcept {
    if (this != &other) {
      module.reset();  // the old module goes before the reference that may keep its code loaded
      module = std::move(other.module);
      info = std::move(other.info);
    }
    return *this;
  }
  ~ModuleInstance() { module.reset(); }

  Module* operator->() const { return module.get(); }
  Module& operator*() const { return *module; }
  explicit operator bool() const { return module != nullptr; }
};

/// Builds a module from checked parameters. Throws std::invalid_argument if the factory returns
/// nothing or a module of another kind than registered; lets the factory's exceptions through.
ModuleInstance instantiate(std::shared_ptr<const ModuleInfo> info, const ParamValues& params);

/// ModuleInfo for module class M (derived from one of the kind bases, constructible from
/// const ParamValues&).
template <class M>
ModuleInfo module_info(std::string name, std::string doc, std::vector<ParamDecl> params) {
  ModuleInfo info;
  info.name = std::move(name);
  info.kind = M::kKind;
  info.doc = std::move(doc);
  info.params = std::move(params);
  info.factory = [](const ParamValues& p) -> std::unique_ptr<Module> { return std::unique_ptr<Module>(new M(p)); };
  return info;
}

class Registry {
 public:
  Registry() = default;
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;
  virtual ~Registry();

  /// Adds a module type. Throws std::invalid_argument for a bad name, a name already taken,
  /// inconsistent parameter declarations or no factory. Virtual so that a plugin's call runs
  /// this program's code, whatever the plugin was linked with.
  virtual void add(ModuleInfo info);
  /// A plugin's registration function failed with this message (used by SPHERES_SCI_PLUGIN).
  virtual void report_plugin_error(const char* message);

  /// Null if unknown.
  std::shared_ptr<const ModuleInfo> find(const std::string& name) const;
  std::vector<std::string> names() const;  ///< sorted
  std::size_t size() const { return modules_.size(); }

 private:
  friend class PluginLoader;
  struct Staging {  // a plugin's additions, committed only if its registration succeeds
    bool active = false;
    std::shared_ptr<void> library;
    std::string origin;
    std::vector<std::shared_ptr<const ModuleInfo>> added;
    std::string error;
  };
  void check(const ModuleInfo& info) const;
  std::map<std::string, std::shared_ptr<const ModuleInfo>> modules_;
  std::vector<std::string> plugin_paths_;  // plugins registered here (canonical paths)
  Staging staging_;
};

/// Registers every built-in module of docs/DESIGN.md §4 (the names tables rely on).
void register_builtin_modules(Registry& registry);

}  // namespace spheres::sci
