// `--set KEY.PATH=VALUE` (repeatable) of sphere_sim run and validate: a table value overridden
// before the table is read (spheres/config/overrides.hpp), checked like one written in the file.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "spheres/config/overrides.hpp"

namespace spheres::app {

inline void add_set_option(CLI::App& cmd, const std::shared_ptr<std::vector<config::Override>>& overrides) {
  cmd.add_option_function<std::vector<std::string>>(
         "--set",
         [overrides](const std::vector<std::string>& texts) {
           for (const std::string& t : texts) {
             try {
               overrides->push_back(config::parse_override(t));
             } catch (const std::invalid_argument& e) {
               throw CLI::ValidationError("--set", e.what());
             }
           }
         },
         "set a table value before it is read, by its key path as errors name it, e.g. "
         "spheres[1].tests[0].maneuvers[0].maneuvers[1].sequence[2].control_position_pd.gain_pos=0.8 (repeatable)")
      ->type_name("KEY.PATH=VALUE")
      ->allow_extra_args(false);
}

}  // namespace spheres::app
