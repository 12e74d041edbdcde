// Every number option of the spheres programs refuses NaN and infinities.
// CLI11's Range validator compares, and every comparison with NaN is false, so `--seconds nan`
// passed it and flew NaN seconds. Called on the finished option tree before parsing, it adds the
// check to each floating-point option (CLI11 names their type FLOAT), in every subcommand: an
// option added later cannot forget it.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>

namespace spheres::cli {

inline void refuse_non_finite(CLI::App& app) {
  const CLI::Validator finite(
      [](std::string& value) -> std::string {
        char* end = nullptr;
        const double x = std::strtod(value.c_str(), &end);
        if (end != value.c_str() && !std::isfinite(x)) return "not a finite number: " + value;
        return "";  // the option's own conversion and checks judge the rest
      },
      "", "finite");
  for (CLI::Option* o : app.get_options())
    if (o->get_type_name().find("FLOAT") != std::string::npos) o->check(finite);
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) refuse_non_finite(*sub);
}

}  // namespace spheres::cli
