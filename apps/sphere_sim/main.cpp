// sphere_sim: command-line front end of the spheres simulation.
//   sphere_sim inspect vehicle <flight|prototype|PATH> [--thrust N] [--com X Y Z] [--json]
//   sphere_sim bench plant [--spheres N] [--seconds S] [--json]
//   sphere_sim validate FILE [--load-plugins]
//   sphere_sim run FILE [--out DIR] [--seed N] [--realtime] [--record DIR] [--quiet]
// Exit codes: 0 success, 1 a run did not finish, 2 bad input or a bad environment (one line
// "error: ..." naming file, line and key where there is one; also a module that threw in flight,
// sci::ModuleError, reported by run.cpp from the summary), 128 + signal when interrupted.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "command.hpp"
#include "finite_options.hpp"
#include "spheres/config/yaml_node.hpp"

int main(int argc, char** argv) {
  using namespace spheres::app;
  CLI::App app{"spheres simulation: inspect vehicles, benchmark, validate and fly maneuver tables", "sphere_sim"};
  app.require_subcommand(1);
  Action action;
  add_inspect_command(app, action);
  add_bench_command(app, action);
  add_validate_command(app, action);
  add_run_command(app, action);
  add_campaign_command(app, action);

  spheres::cli::refuse_non_finite(app);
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
  // Whatever stops a command is one escaped `error:` line and exit 2 (bad input or a bad
  // environment); 1 is kept for "a test did not finish" (run.cpp).
  try {
    return action();
  } catch (const spheres::config::ConfigError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", spheres::config::one_line(e.what()));
  } catch (...) {
    fmt::print(stderr, "error: stopped by an exception that is not a std::exception\n");
  }
  return kExitBadInput;
}
