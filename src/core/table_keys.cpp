#include "spheres/config/table_keys.hpp"

namespace spheres::config {

const std::vector<std::string>& table_keys() {
  static const std::vector<std::string> keys = {"format", "name", "testbed", "vehicle", "plugins",
                                                "simulation", "ground", "spheres", "pads"};
  return keys;
}

const std::vector<std::string>& table_sphere_keys() {
  static const std::vector<std::string> keys = {"id", "pads_master", "true_initial_state", "init",
                                                "tests", "faults", "vehicle"};
  return keys;
}

}  // namespace spheres::config
