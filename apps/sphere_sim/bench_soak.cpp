// `sphere_sim bench soak [--hours H] [--spheres N] [--telemetry-rate HZ] [--out DIR] [--json]`:
// N spheres (default 3) fly H hours (default 24) in lockstep — station keeping between two
// points 10 cm apart, a maneuver change every 15 minutes, for ever — with telemetry written at a
// decimated rate. After every simulated hour it reads the process's resident set (/proc/self/statm);
// at the end it checks the counters against the clock (one propulsion job per millisecond per
// sphere: a counter that wrapped or stalled shows) and the telemetry files against the run's
// estimate (the cap `run` warns about). A long flight must not grow: the flight software and
// the plant allocate nothing after start, the harness's per-maneuver records are reserved.
// After every simulated hour the crew gives each sphere a full CO2 tank (Plant::replace_tank; the
// reference's housekeeping between tests, 4.3): with the thesis filter one 0.172 kg tank left
// sphere 2 dry after 3.3 h, after which the spheres drifted into the walls (not after the last
// hour: the summary's propellant is that hour's).
// The resident set is read after the swap, at the end of every whole hour of flight; the gate
// compares the first with the last of these (the run's summary, written after the flight, is
// reported beside them but is not a long flight's growth).
// The spheres fly the MEKF (pads: {filter: mekf}): the thesis filter has no gyro-bias state (its
// rate is the gyro's, 3.4), and the plant's bias walks (5e-5 rad/s/sqrt(s), 1 sigma 0.009 rad/s
// after 9 h). With it, this hold's propellant use grew from 0.02-0.05 to 0.13-0.15 kg an hour as
// the controllers fought phantom rates of up to 0.02 rad/s, and sphere 2's estimate diverged
// (1.05 m) after 12 h; the MEKF estimates the bias and holds 2 cm over the 24 h (measured, seed 7).
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "hold_table.hpp"
#include "scratch_folder.hpp"
#include "spheres/plant/plant.hpp"
#include "simulation.hpp"

namespace spheres::app {
namespace {

struct SoakOptions {
  double hours = 24.0;
  int spheres = 3;
  double telemetry_rate = 0.1;  // [Hz] rows per second per sphere
  std::string out;              // empty: a private temporary folder, removed afterwards
  bool json = false;
};

constexpr double kMaxRssGrowth = 0.01;       // the gate: ≤ 1 % from the first hour's end to the last
constexpr const char* kSoakFilter = "mekf";  // see the header: a day needs the gyro bias estimated

std::uint64_t resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  std::uint64_t size = 0, resident = 0;
  statm >> size >> resident;
  return resident * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
}

int bench_soak(const SoakOptions& o) {
  namespace fs = std::filesystem;
  const double seconds = o.hours * 3600.0;
  std::optional<ScratchFolder> scratch;  // no --out: a private folder, removed on every way out
  if (o.out.empty()) scratch.emplace("spheres-soak-");
  const std::string dir = scratch ? scratch->path() : o.out;
  fs::create_directories(dir);
  const std::string table = dir + "/soak.yaml";
  {
    std::ofstream f(table);
    f << hold_table(o.spheres, seconds, kSoakFilter);
    if (!f.flush()) throw std::runtime_error("cannot write " + table);
  }
  sim::SimOptions so;
  so.table = table;
  so.out_dir = dir + "/run";
  so.telemetry_rate_hz = o.telemetry_rate;
  sim::SimSummary s;
  std::vector<std::uint64_t> rss;  // after each simulated hour of flight
  std::uint64_t rss_end = 0;        // after the run and its summary
  double estimate = 0.0;
  {
    sim::Simulation simulation(so);
    estimate = simulation.telemetry_estimate_bytes();
    const int whole_hours = static_cast<int>(std::floor(o.hours));
    for (int h = 1; h <= whole_hours && h * 3600.0 <= seconds; ++h) {
      simulation.advance(3600 * 1000);
      if (h * 3600.0 < seconds)  // not after the last: the summary's propellant is that hour's
        for (int id = 1; id <= o.spheres; ++id) simulation.plant().replace_tank(id);
      rss.push_back(resident_bytes());
      if (!o.json) fmt::print(stderr, "soak: {} h simulated, resident {:.1f} MB\n", h, static_cast<double>(rss.back()) / 1e6);
    }
    s = simulation.run();
    rss_end = resident_bytes();
  }
  if (rss.empty()) rss.push_back(rss_end);  // under an hour: the one reading there is

  // Counters against the clock: one propulsion job per millisecond per sphere.
  const double expected_ticks = s.sim_seconds * 1000.0;
  bool counters_ok = true, flight_ok = true;
  nlohmann::json per_sphere = nlohmann::json::array();
  for (const sim::SphereSummary& sp : s.spheres) {
    std::uint64_t propulsion = 0, control = 0;
    for (const sim::TaskTiming& t : sp.timing) {
      if (t.task == "propulsion") propulsion = t.jobs;
      if (t.task == "control") control = t.jobs;
    }
    // Control runs at 10 Hz once powered (from t = 0 here).
    const bool ok = std::fabs(static_cast<double>(propulsion) - expected_ticks) <= 2.0 &&
                    std::fabs(static_cast<double>(control) - s.sim_seconds * 10.0) <= 0.01 * s.sim_seconds * 10.0 + 2.0;
    counters_ok = counters_ok && ok;
    // The flight itself: every maneuver change came (one per 900 s), the estimate stayed with the
    // truth and the sphere off the walls.
    const bool flew = sp.maneuvers_run >= static_cast<int>(s.sim_seconds / 900.0) && !sp.estimator_diverged && !sp.left_volume;
    flight_ok = flight_ok && flew;
    per_sphere.push_back({{"id", sp.id}, {"propulsion_jobs", propulsion}, {"control_jobs", control},
                          {"maneuvers_run", sp.maneuvers_run}, {"tracking_dropped", sp.tracking_dropped},
                          {"propellant_used_kg", sp.propellant_used_kg}, {"tank_empty_at_s", sp.tank_empty_at_s},
                          {"left_volume", sp.left_volume}, {"estimation_error_max_m", sp.estimation_error_max_m},
                          {"reacquisitions", sp.reacquisitions}, {"estimator_diverged", sp.estimator_diverged},
                          {"counters_consistent", ok}, {"flew", flew}});
  }
  std::uint64_t telemetry_bytes = 0;
  for (const std::string& f : s.telemetry_files) telemetry_bytes += fs::file_size(fs::path(so.out_dir) / f);
  const std::uint64_t first = rss.front(), last = rss.back();
  const double growth = (static_cast<double>(last) - static_cast<double>(first)) / static_cast<double>(first);
  const bool rss_ok = growth <= kMaxRssGrowth;
  const bool telemetry_ok = static_cast<double>(telemetry_bytes) <= estimate;

  nlohmann::json j = {{"hours", o.hours},
                      {"spheres", o.spheres},
                      {"sim_seconds", s.sim_seconds},
                      {"wall_seconds", s.wall_seconds},
                      {"speedup", s.speedup},
                      {"rss_bytes_per_hour", rss},
                      {"rss_growth_pct", 100.0 * growth},
                      {"rss_ok", rss_ok},
                      {"rss_end_bytes", rss_end},
                      {"pads_filter", kSoakFilter},
                      {"flight_ok", flight_ok},
                      {"counters_consistent", counters_ok},
                      {"telemetry_bytes", telemetry_bytes},
                      {"telemetry_estimate_bytes", estimate},
                      {"telemetry_ok", telemetry_ok},
                      {"run_exit_code", s.exit_code},
                      {"per_sphere", per_sphere}};
  if (o.json) {
    fmt::print("{}\n", j.dump(2));
  } else {
    fmt::print("soak: {} sphere(s), {:.0f} s simulated in {:.1f} s wall ({:.0f}x real time)\n", o.spheres, s.sim_seconds,
               s.wall_seconds, s.speedup);
    fmt::print("  resident set: {:.2f} MB after the first hour, {:.2f} MB after the last: {:+.3f} % ({}); "
               "{:.2f} MB after the run's summary\n",
               static_cast<double>(first) / 1e6, static_cast<double>(last) / 1e6, 100.0 * growth,
               rss_ok ? "ok, <= 1 %" : "GROWS, > 1 %", static_cast<double>(rss_end) / 1e6);
    fmt::print("  counters: {}\n", counters_ok ? "one propulsion job per ms and 10 control jobs per s on every sphere"
                                               : "INCONSISTENT with the clock (see --json)");
    fmt::print("  telemetry: {:.1f} MB written, estimate {:.1f} MB ({})\n", static_cast<double>(telemetry_bytes) / 1e6,
               estimate / 1e6, telemetry_ok ? "within" : "PAST IT");
    for (const auto& p : per_sphere)
      fmt::print("  sphere {}: {} maneuvers, propellant used {:.4f} kg{}{}{}\n", p["id"].get<int>(),
                 p["maneuvers_run"].get<int>(), p["propellant_used_kg"].get<double>(),
                 p["tank_empty_at_s"].get<double>() >= 0 ? fmt::format(", tank empty at {:.0f} s", p["tank_empty_at_s"].get<double>()) : "",
                 p["left_volume"].get<bool>() ? ", touched a wall" : "",
                 p["estimator_diverged"].get<bool>() ? ", estimate diverged" : "");
  }
  return rss_ok && counters_ok && telemetry_ok && flight_ok ? 0 : 1;
}

}  // namespace

void add_bench_soak_command(CLI::App& bench, Action& action) {
  auto* cmd = bench.add_subcommand("soak", "N spheres for H simulated hours in lockstep: resident memory, counters, telemetry size");
  auto opt = std::make_shared<SoakOptions>();
  cmd->add_option("--hours", opt->hours, "simulated hours (default 24)")->check(CLI::Range(0.1, 240.0));
  cmd->add_option("--spheres", opt->spheres, "1, 2 or 3 (default 3)")->check(CLI::Range(1, 3));
  cmd->add_option("--telemetry-rate", opt->telemetry_rate, "telemetry rows per second per sphere (default 0.1)")
      ->check(CLI::Range(0.001, 1000.0));
  cmd->add_option("--out", opt->out, "keep the table, telemetry and summary here (default: a temporary folder, removed)");
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->callback([&action, opt] { action = [opt] { return bench_soak(*opt); }; });
}

}  // namespace spheres::app
