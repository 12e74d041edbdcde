// The boundary between this program and plugin code.
//
// Whatever a plugin's code does — throw something that is not a std::exception, throw a
// std::exception, or crash — the program reports it as one located line naming the plugin, the
// module and its place in the table:
//   - at load time (entry point, module factory) as a config::ConfigError at the table entry;
//   - while flying (a module's reset or step, called by sci::Maneuver) as a ModuleError, which
//     ends the run: `sphere_sim run` prints "error: <what>" and exits 2;
//   - on SIGSEGV, SIGBUS, SIGFPE or SIGILL while plugin code runs, the crash handler writes one
//     line "fatal: SIGSEGV in plugin code: <site>" to stderr with write(2) and hands the signal
//     back to its previous disposition (by default: the process dies of it, exit status 128 + sig).
//     Nothing else runs in the handler: no stdio buffer is flushed, no file is half-written by it.
//
// Which plugin code is running is kept per thread (each sphere's control task has its own) in
// static thread-local storage that the handler can read: a pointer to a description formatted
// before flight. Setting it around a call is two stores, without allocation, lock or I/O.
#pragma once

#include <stdexcept>
#include <string>

namespace spheres::sci {

/// A module failed while flying (its reset or step threw). what() is one line
/// "file:line:column: module 'name' of plugin '/path.so' threw in step: <the exception's text>".
class ModuleError : public std::runtime_error {
 public:
  explicit ModuleError(const std::string& message) : std::runtime_error(message) {}
};

/// The text of the exception being handled (call inside a catch block): its what() for a
/// std::exception, else a sentence saying it was of another type.
std::string current_exception_text();

/// Installs the process-wide crash handler for SIGSEGV, SIGBUS, SIGFPE and SIGILL where it is not
/// installed already (it may have been replaced since the last call). The PluginLoader calls it
/// before it opens a plugin. Outside plugin code the handler passes the signal straight on to the
/// disposition it replaced.
void install_plugin_crash_handler();

/// Marks the calling thread as running the plugin code `site` describes until destruction (the
/// previous mark is restored, so calls may nest). `site` must stay valid and unchanged meanwhile;
/// null marks "no plugin code". Cheap: for the real-time step path.
class PluginCallScope {
 public:
  explicit PluginCallScope(const char* site) noexcept;
  ~PluginCallScope();
  PluginCallScope(const PluginCallScope&) = delete;
  PluginCallScope& operator=(const PluginCallScope&) = delete;

 private:
  const char* previous_;
};

/// The description the crash handler prints for this thread now (null outside plugin code).
const char* running_plugin_site() noexcept;

}  // namespace spheres::sci
