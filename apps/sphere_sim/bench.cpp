// `sphere_sim bench ...`: benchmarks that print figures (speed targets are shown here, never by
// timed unit tests).
#include "command.hpp"

namespace spheres::app {

void add_bench_command(CLI::App& app, Action& action) {
  auto* bench = app.add_subcommand("bench", "Benchmarks that print figures");
  bench->require_subcommand(1);
  add_bench_plant_command(*bench, action);
  add_bench_pads_command(*bench, action);
  add_bench_calibration_command(*bench, action);
  add_bench_jitter_command(*bench, action);
  add_bench_soak_command(*bench, action);
  add_bench_speed_command(*bench, action);
}

}  // namespace spheres::app
