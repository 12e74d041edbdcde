// Where a maneuver table's plugins may come from, and checking one without running it.
// Loading a shared library runs its code (its constructors, then the entry
// point), so a table may only name libraries in directories its user chose to trust:
//   - the table's own directory, or below it;
//   - the install's plugin folder, P/lib/spheres/plugins next to P/bin where the program runs
//     from (cmake/SpheresInstall.cmake); a program run from its build tree also trusts the build's
//     plugin folder (build/src/gnc/plugins), which is where the project's own plugins are built;
//   - each directory of the colon-separated environment variable SPHERES_PLUGIN_PATH.
// The path is resolved first (absolute, symbolic links followed): a link in the table's directory
// to a library elsewhere counts as elsewhere. The file, and every directory from it up to and
// including the allowed directory it lies in, must not be group- or world-writable — sticky
// directories such as /tmp included: whoever may write there could have put the library there.
// Keep a table that lists plugins next to them in a private directory (mode 0755 or 0700).
#pragma once

#include <string>
#include <vector>

namespace spheres::sci {

struct PluginPolicy {
  /// Allowed directories, resolved, without duplicates, in the order messages list them.
  std::vector<std::string> roots;

  /// The directories above for a table file (its directory, the install's or build's plugin
  /// folder, SPHERES_PLUGIN_PATH as the environment has it now). Directories that do not exist
  /// are left out.
  static PluginPolicy for_table(const std::string& table_file);
};

/// The install's plugin folder for the running program (empty when it does not exist), and the
/// build tree's when the program runs from the build tree (else empty).
std::string install_plugin_dir();
std::string build_plugin_dir();

/// Resolves `path` and checks it against `policy`: returns the resolved path. Throws PluginError
/// NotFound (no such file, not a regular file) or NotAllowed (outside every allowed directory, or
/// a group/world-writable file or directory), with a message that says why and lists the
/// allowed directories. Runs no code of the file.
std::string check_plugin_path(const std::string& path, const PluginPolicy& policy);

/// Reads the file as an ELF image without loading it: throws PluginError NotLoadable when it is
/// unreadable or not an ELF64 shared object for this machine, MissingEntry when its dynamic symbol
/// table does not define the entry function (kPluginEntrySymbol). Every offset is checked
/// against the file's size; a malformed file is an error, never a crash.
void inspect_plugin_file(const std::string& path);

}  // namespace spheres::sci
