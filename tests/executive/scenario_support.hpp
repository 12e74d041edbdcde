// Helpers for the executive's scenario tests: fly a table in lockstep with in-memory telemetry.
#pragma once

#include <string>

#include "simulation.hpp"

namespace spheres::test {

inline std::string data_table(const std::string& name) { return std::string(SPHERES_TEST_DATA_DIR) + "/" + name; }
inline std::string config_table(const std::string& name) {
  return std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/" + name;
}

inline sim::SimOptions lockstep_options(const std::string& table) {
  sim::SimOptions o;
  o.table = table;
  o.memory_telemetry = true;
  return o;
}

}  // namespace spheres::test
