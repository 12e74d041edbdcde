// SCI plugins: a shared library that adds module types to a Registry.
//
// A plugin exports one C function,
//     extern "C" int spheres_register_modules(spheres::sci::Registry* registry, int abi_version);
// which returns 0 on success. Write it with SPHERES_SCI_PLUGIN(fn), which checks that the
// program's ABI version equals the one the plugin was compiled against (returning the plugin's
// version when not) and turns exceptions into an error report. See src/gnc/MODULES.md.
//
// The PluginLoader opens libraries with dlopen and owns the handles. It trusts the path it is
// given: a table's plugins are first resolved and checked against the allowed directories
// (plugin_policy.hpp), which is what the table loader does. Whatever the entry point throws, std
// exception or not, becomes a PluginError; a crash in it is named by the crash handler
// (plugin_boundary.hpp), which the loader installs before it opens the first library.
//
// Every ModuleInfo registered
// by a plugin, and every module instance made from one, holds a reference to its library, so the
// code stays mapped for as long as anything made from it exists — whatever order the loader,
// registry and plans are destroyed in. There are no static loader objects.
#pragma once

#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "spheres/sci/registry.hpp"

/// Bumped whenever a type a plugin sees (module.hpp, params.hpp, registry.hpp, types.hpp)
/// changes layout or meaning.
#ifndef SPHERES_SCI_ABI_VERSION
// 2: ModuleInfo::check and ModuleInfo::shares_state (plan checks against the room).
#define SPHERES_SCI_ABI_VERSION 2
#endif

namespace spheres::sci {

inline constexpr int kAbiVersion = SPHERES_SCI_ABI_VERSION;
inline constexpr const char* kPluginEntrySymbol = "spheres_register_modules";
using PluginEntry = int (*)(Registry*, int);

class PluginError : public std::runtime_error {
 public:
  enum class Code {
    NotFound,
    NotLoadable,
    MissingEntry,
    AbiMismatch,
    RegistrationFailed,
    EntryThrew,  ///< the entry point let an exception out (any type)
    NotAllowed,  ///< outside the allowed directories, or group/world-writable (plugin_policy.hpp)
  };
  PluginError(Code code, const std::string& message) : std::runtime_error(message), code_(code) {}
  Code code() const { return code_; }

 private:
  Code code_;
};

class PluginLoader {
 public:
  PluginLoader() = default;
  PluginLoader(const PluginLoader&) = delete;
  PluginLoader& operator=(const PluginLoader&) = delete;
  ~PluginLoader();

  /// Opens `path`, checks the entry symbol and the ABI version and registers the plugin's
  /// modules into `registry` (all or none). Loading the same file into the same registry again
  /// does nothing. Throws PluginError. `listed_at` (e.g. "table.yaml:5:11") goes into the crash
  /// handler's line if the entry point crashes.
  void load(const std::string& path, Registry& registry, const std::string& listed_at = {});
  /// Canonical paths of the libraries opened, in load order.
  std::vector<std::string> loaded() const;

 private:
  struct Library {
    std::string path;
    std::shared_ptr<void> handle;
    PluginEntry entry = nullptr;
  };
  std::vector<Library> libraries_;
};

}  // namespace spheres::sci

/// Defines the plugin entry point; `fn` is `void fn(spheres::sci::Registry&)`.
#define SPHERES_SCI_PLUGIN(fn)                                                                     \
  extern "C" __attribute__((visibility("default"))) int spheres_register_modules(                  \
      ::spheres::sci::Registry* registry, int abi_version) {                                       \
    if (registry == nullptr || abi_version != SPHERES_SCI_ABI_VERSION) return SPHERES_SCI_ABI_VERSION; \
    try {                                                                                          \
      fn(*registry);                                                                               \
      return 0;                                                                                    \
    } catch (const std::exception& e) {                                                            \
      registry->report_plugin_error(e.what());                                                     \
    } catch (...) {                                                                                \
      registry->report_plugin_error("unknown exception");                                         \
    }                                                                                              \
    return -1;                                                                                     \
  }
