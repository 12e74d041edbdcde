// sphere_sim: command-line front end of the spheres simulation.
//   sphere_sim inspect vehicle <flight|prototype|PATH> [--thrust N] [--com X Y Z] [--json]
//   sphere_sim bench plant [--spheres N] [--seconds S] [--json]
// Exit codes: 0 success, 2 bad input (with a one-line message naming file, line and key).
#include <cstdio>
#include <exception>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "bench_plant.hpp"
#include "inspect_vehicle.hpp"
#include "spheres/config/yaml_node.hpp"

namespace {
constexpr int kExitBadInput = 2;
}

int main(int argc, char** argv) {
  CLI::App app{"spheres simulation: inspect vehicles (and, with later issues, validate and fly maneuver tables)",
               "sphere_sim"};
  app.require_subcommand(1);

  auto* inspect = app.add_subcommand("inspect", "Show what the software derives from a configuration");
  inspect->require_subcommand(1);
  spheres::app::InspectVehicleOptions vopt;
  double thrust = 0.0;
  std::vector<double> com;
  auto* vehicle = inspect->add_subcommand("vehicle", "Thruster table, M^-1, M, effectiveness and axis authority");
  vehicle->add_option("vehicle", vopt.vehicle, "flight, prototype, or a path to a vehicle YAML file")->required();
  auto* thrust_opt = vehicle->add_option("--thrust", thrust, "steady thrust per thruster [N] (default: the vehicle's)");
  auto* com_opt = vehicle->add_option("--com", com, "centre of mass X Y Z [m], body frame (default: the vehicle's)")
                      ->expected(3);
  vehicle->add_flag("--json", vopt.json, "print JSON instead of tables");

  auto* bench = app.add_subcommand("bench", "Benchmarks that print figures");
  bench->require_subcommand(1);
  spheres::app::BenchPlantOptions bopt;
  int bench_spheres = 0;
  auto* bench_plant = bench->add_subcommand("plant", "Wall time per simulated second of the plant, sensors at full rate");
  auto* spheres_opt = bench_plant->add_option("--spheres", bench_spheres, "1, 2 or 3 (default: run 1 and 3)")
                          ->check(CLI::Range(1, 3));
  bench_plant->add_option("--seconds", bopt.seconds, "simulated seconds per case")->check(CLI::Range(0.1, 36000.0));
  bench_plant->add_flag("--json", bopt.json, "print JSON");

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

  try {
    if (*vehicle) {
      if (*thrust_opt) {
        if (!(thrust > 0.0) || thrust > 10.0) {
          fmt::print(stderr, "error: --thrust: {} is out of range (0, 10] N\n", thrust);
          return kExitBadInput;
        }
        vopt.thrust = thrust;
      }
      if (*com_opt) vopt.center_of_mass = spheres::Vec3(com[0], com[1], com[2]);
      return spheres::app::inspect_vehicle(vopt);
    }
    if (*bench_plant) {
      if (*spheres_opt) bopt.spheres = bench_spheres;
      return spheres::app::bench_plant(bopt);
    }
  } catch (const spheres::config::ConfigError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
  return kExitBadInput;
}
