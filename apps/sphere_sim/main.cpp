// sphere_sim: command-line front end of the spheres simulation.
//   sphere_sim inspect vehicle <flight|prototype|PATH> [--thrust N] [--com X Y Z] [--json]
//   sphere_sim bench plant [--spheres N] [--seconds S] [--json]
//   sphere_sim validate FILE [--load-plugins]
//   sphere_sim run FILE [--out DIR] [--seed N] [--realtime] [--record DIR] [--quiet]
// Exit codes: 0 success, 1 a run did not finish, 2 bad input (with a one-line message naming
// file, line and key), also when a table's module threw while flying (sci::ModuleError).
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "command.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/sci/plugin_boundary.hpp"

int main(int argc, char** argv) {
  using namespace spheres::app;
  CLI::App app{"spheres simulation: inspect vehicles, benchmark, validate and fly maneuver tables", "sphere_sim"};
  app.require_subcommand(1);
  Action action;
  add_inspect_command(app, action);
  add_bench_command(app, action);
  add_validate_command(app, action);
  add_run_command(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  if (!action) return kExitBadInput;
  try {
    return action();
  } catch (const spheres::config::ConfigError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kExitBadInput;
  } catch (const spheres::sci::ModuleError& e) {  // a module of the table failed in flight: located
    fmt::print(stderr, "error: {}\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
}
