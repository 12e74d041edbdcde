// Parameter overrides by key path: a table is loaded, then values are set at key paths such as
//   spheres[1].tests[0].maneuvers[0].maneuvers[1].sequence[2].control_position_pd.gain_pos
// before any loader reads it, so an overridden value is checked exactly like one written in the
// file and a bad one is reported the same way (file:line:column: key.path: what). The key paths
// are those of the file as written (before `repeat` expansion), the paths every error names.
// Used by `sphere_sim run/validate --set` and by the Python module's `overrides=`.
#pragma once

#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "spheres/config/yaml_node.hpp"

namespace spheres::config {

struct Override {
  std::string key_path;  ///< name(.name | [index])*
  YAML::Node value;      ///< a scalar, list or map
};

/// "key.path=value" (the command line's --set): the value is YAML text (0.8, mekf, [1, 2, 3]).
/// Throws std::invalid_argument on a text without '=' or with an empty side or bad YAML.
Override parse_override(const std::string& text);

/// Sets every override's value in `root`'s document, in order. Where the file already has a value
/// of the same shape (a scalar for a scalar, a list of the same length, a map) it is changed in
/// place and keeps its line and column, so a bad value is reported at the key it overrides; a
/// value of another shape replaces the old one and is reported by key path alone. The last key of
/// a path may be new (a parameter the file leaves at its default); every other step must exist.
/// Throws ConfigError at the deepest node reached for a path that does not fit the document.
void apply_overrides(const Node& root, const std::vector<Override>& overrides);

}  // namespace spheres::config
