// Runs a loader call that must fail and returns its config::ConfigError (the test fails when the
// call succeeds or throws anything else).
#pragma once

#include <stdexcept>

#include <catch2/catch.hpp>

#include "spheres/config/yaml_node.hpp"

namespace spheres::test {

template <typename F>
config::ConfigError expect_config_error(F&& fn) {
  try {
    fn();
  } catch (const config::ConfigError& e) {
    return e;
  }
  FAIL("expected a ConfigError");
  throw std::logic_error("unreachable");
}

}  // namespace spheres::test
