// The module registry: every module type a maneuver table can name, with its kind, parameter
// declarations and factory. Built-ins are added by register_builtin_modules(); plugins add theirs
// through the C entry point of plugin.hpp. No static registration objects: a program builds its
// registry explicitly, so two registries (e.g. three spheres in one process) never interfere.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "spheres/sci/module.hpp"
#include "spheres/sci/params.hpp"

namespace spheres::sci {

using ModuleFactory = std::function<std::unique_ptr<Module>(const ParamValues&)>;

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

/// Registers every built-in module of DESIGN.md §4 (the names tables rely on).
void register_builtin_modules(Registry& registry);

}  // namespace spheres::sci
