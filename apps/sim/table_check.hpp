// Every check of a maneuver table short of flying it, as `sphere_sim validate` and the Python
// module's spheres.validate run them: the SCI table loader, the plant's scenario reader, the PADS
// configuration, the run's limits, the plan against the room and vehicles, and the ground script.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace spheres::config {
class Node;
}

namespace spheres::sim {

struct TableCheck {
  std::string plan;              ///< the expanded plan, as sci::describe prints it
  std::string testbed;           ///< the plant's test bed
  std::size_t spheres = 0;
  std::uint64_t seed = 0;        ///< simulation.seed
  double duration_limit = 0.0;   ///< [s]
  std::size_t plugins = 0;       ///< plugins the table names
  int unchecked_modules = 0;     ///< modules only an unloaded plugin could provide
};

/// Throws config::ConfigError (file, line, column, key path) at the first problem. Plugins are
/// loaded (their code runs) only with `load_plugins`; else they are checked as files. `panel`: the
/// table is flown from sphere_ctl's panel, so its ground script may be empty.
TableCheck check_table(const config::Node& root, bool load_plugins, bool panel);

}  // namespace spheres::sim
