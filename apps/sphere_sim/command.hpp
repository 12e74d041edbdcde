// Each sphere_sim subcommand lives in its own file and registers itself on the CLI11 tree with an
// add_*_command function; the one the user picked leaves its action in `action`, which main runs.
// Actions return the exit code: 0 success, 1 a run did not finish, 2 bad input or a bad
// environment (also an error that stopped a run), 128 + signal when a run was interrupted.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace spheres::app {

using Action = std::function<int()>;

constexpr int kExitBadInput = 2;

void add_inspect_command(CLI::App& app, Action& action);      // inspect_vehicle.cpp
void add_bench_command(CLI::App& app, Action& action);        // bench.cpp: bench plant, bench pads, ...
void add_bench_plant_command(CLI::App& bench, Action& action);  // bench_plant.cpp
void add_bench_pads_command(CLI::App& bench, Action& action);   // bench_pads.cpp
void add_bench_calibration_command(CLI::App& bench, Action& action);  // bench_calibration.cpp
void add_bench_jitter_command(CLI::App& bench, Action& action);  // bench_jitter.cpp
void add_bench_soak_command(CLI::App& bench, Action& action);    // bench_soak.cpp
void add_bench_speed_command(CLI::App& bench, Action& action);   // bench_speed.cpp
void add_validate_command(CLI::App& app, Action& action);     // validate.cpp: check a maneuver table, print the plan
void add_run_command(CLI::App& app, Action& action);          // run.cpp
void add_campaign_command(CLI::App& app, Action& action);     // campaign.cpp: campaign and merge

}  // namespace spheres::app
