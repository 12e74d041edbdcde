// `sphere_sim bench calibration [--seeds N] [--echoes] [--json]`: the whole chain of the
// offline beacon calibration, per seed — fly the survey (config/tests/calibration_survey.yaml) on
// the misplaced layout, record it, calibrate it from the first 5 minutes and from all 10, then fly
// example 1 on the misplaced layout with the flight software given (a) the nominal layout, (b) the
// calibrated one, (c) the true one — and print the PADS position RMS of each flight. With --echoes
// also the layout error of surveys with no echoes, 5 % echoes, and 5 % without the robust loss.
// The calibrations run as sphere_calibrate processes (found beside this program): sphere_sim does not
// link the calibration library, whose Ceres and its solvers' libraries (SuiteSparse, LAPACK, glog)
// would cost every sphere_sim process 3 ms of loading before main.
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "child_process.hpp"
#include "command.hpp"
#include "scratch_folder.hpp"
#include "simulation.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/model/testbed.hpp"
#include "spheres/math/rigid_alignment.hpp"

namespace spheres::app {
namespace {

namespace fs = std::filesystem;

// Example 1 with the flight software's testbed replaced and the plant flying the true layout.
std::string variant(const std::string& dir, const std::string& name, const std::string& testbed,
                    const std::string& true_testbed, std::uint64_t seed) {
  YAML::Node t = YAML::LoadFile(config::resolve("tests", "example1_waypoints"));
  t["testbed"] = testbed;
  t["simulation"]["true_testbed"] = true_testbed;
  t["simulation"]["seed"] = seed;
  const std::string path = dir + "/" + name + ".yaml";
  std::ofstream(path) << YAML::Dump(t) << "\n";
  return path;
}

// The survey flown on the misplaced layout with another echo rate.
std::string echo_survey(const std::string& dir, double echo_rate) {
  YAML::Node tb = YAML::LoadFile(config::resolve("testbeds", "iss_misplaced"));
  tb["ultrasound"]["echo_rate"] = echo_rate;
  const std::string tb_path = dir + "/iss_misplaced_echo" + std::to_string(static_cast<int>(echo_rate * 100)) + ".yaml";
  std::ofstream(tb_path) << YAML::Dump(tb) << "\n";
  YAML::Node t = YAML::LoadFile(config::resolve("tests", "calibration_survey"));
  t["simulation"]["true_testbed"] = tb_path;
  const std::string path = dir + "/survey_echo" + std::to_string(static_cast<int>(echo_rate * 100)) + ".yaml";
  std::ofstream(path) << YAML::Dump(t) << "\n";
  return path;
}

// RMS of |calibrated − true| over the beacons [m]: in the testbed frame (as the gauge defines it),
// and after the best rigid alignment of the calibrated layout onto the true one.
struct LayoutError {
  double frame = 0.0, aligned = 0.0;
};
LayoutError layout_error(const std::vector<Vec3>& est, const Testbed& truth) {
  if (est.empty() || est.size() != truth.beacons.size())
    throw std::runtime_error(fmt::format("the calibration gave {} beacons; the true layout has {}", est.size(), truth.beacons.size()));
  double sq = 0.0;
  std::vector<Vec3> tru;
  for (std::size_t j = 0; j < est.size(); ++j) {
    sq += (est[j] - truth.beacons[j].position).squaredNorm();
    tru.push_back(truth.beacons[j].position);
  }
  return {std::sqrt(sq / static_cast<double>(est.size())), rigid_aligned_rms(est, tru)};
}
// What the bench reads of a calibration: sphere_calibrate's report.json. The beacons come from the
// report, not from the written test bed: a survey calibrated without a robust loss may place a
// beacon outside the volume, which the test-bed loader rightly refuses, and its error is what the
// bench reports.
struct Calibrated {
  double total_seconds = 0.0;   // the solve and the covariance [s]
  double speed_of_sound = 0.0;  // [m/s]
  std::vector<Vec3> beacons;    // calibrated positions, in the report's (the test bed's) order [m]
};

// sphere_calibrate LOG --testbed iss --out OUT --report OUT.report [--max-seconds S] [--loss L]:
// its exit status 0 (calibrated) or a std::runtime_error naming the command and the status.
Calibrated calibrate(const std::string& log_dir, const std::string& out, double max_seconds, const std::string& loss) {
  std::vector<std::string> argv = {sibling_program("sphere_calibrate", "SPHERES_CALIBRATE_BIN"), log_dir, "--testbed", "iss", "--out",
                                   out, "--report", out + ".report", "--loss", loss, "--quiet"};
  if (max_seconds > 0.0) argv.insert(argv.end(), {"--max-seconds", fmt::format("{}", max_seconds)});
  ChildProcess p(argv, out + ".stdout");
  const int status = p.wait(1800.0);
  if (status != 0) {
    std::string command;
    for (const std::string& a : argv) command += (command.empty() ? "" : " ") + a;
    throw std::runtime_error(fmt::format("not calibrated: `{}` exited {} (0: calibrated, 1: the solver failed, 2: bad input, 3: "
                                         "not observable; -1: stopped after 30 minutes or killed by a signal)",
                                         command, status));
  }
  std::ifstream f(out + ".report/report.json");
  const nlohmann::json r = nlohmann::json::parse(f);
  Calibrated c{r.at("speed").at("total_seconds").get<double>(), r.at("speed_of_sound").at("calibrated_m_s").get<double>(), {}};
  for (const nlohmann::json& b : r.at("beacons")) {
    const auto xyz = b.at("calibrated_m").get<std::vector<double>>();
    c.beacons.emplace_back(xyz.at(0), xyz.at(1), xyz.at(2));
  }
  return c;
}

// Flies `table` with `seed`, recording into dir/log_NAME; calibrates all of it with `loss`; the
// layout's RMS error against the truth [m].
double survey_error(const std::string& table, std::uint64_t seed, const std::string& dir, const std::string& name,
                    const std::string& loss, const Testbed& truth) {
  sim::SimOptions o;
  o.table = table;
  o.seed = seed;
  o.record_dir = dir + "/log_" + name;
  sim::Simulation(o).run();
  return layout_error(calibrate(o.record_dir, dir + "/calibrated_" + name + ".yaml", 0.0, loss).beacons, truth).frame;
}

double pads_rms(const std::string& table) {
  sim::SimOptions o;
  o.table = table;
  sim::Simulation s(o);
  return s.run().spheres.front().estimation_position_rms_m;
}


}  // namespace

void add_bench_calibration_command(CLI::App& bench, Action& action) {
  auto* cmd = bench.add_subcommand("calibration", "Survey, record, calibrate and fly example 1 on nominal / calibrated / true layouts");
  auto seeds = std::make_shared<int>(3);
  auto json = std::make_shared<bool>(false);
  auto echoes = std::make_shared<bool>(false);
  cmd->add_option("--seeds", *seeds, "seeds 1..N")->check(CLI::Range(1, 20));
  cmd->add_flag("--echoes", *echoes, "also: the survey with no echoes, with 5 % echoes, and with 5 % and no robust loss");
  cmd->add_flag("--json", *json, "print the figures as JSON");
  cmd->callback([&action, seeds, json, echoes] {
    action = [seeds, json, echoes]() -> int {
      const ScratchFolder scratch("spheres_bench_calibration_");
      const fs::path dir = scratch.path();
      const std::string truth_path = config::resolve("testbeds", "iss_misplaced");
      const Testbed truth = load_testbed(truth_path);
      nlohmann::json out = nlohmann::json::array();
      std::array<double, 3> echo_sq{};  // over the seeds: no echoes, 5 %, 5 % without a robust loss
      if (!*json)
        fmt::print("{:>4} {:>13} {:>13} {:>9} {:>9} {:>10} {:>10} {:>10} {:>7} {:>7}\n", "seed", "layout 5 min", "layout 10 min",
                   "c error", "solve [s]", "PADS (a)", "PADS (b)", "PADS (c)", "b/c", "b/a");
      // (layout: RMS |calibrated - true| in the testbed frame; "aligned" lines: after a rigid alignment)
      for (int seed = 1; seed <= *seeds; ++seed) {
        const std::string run = (dir / ("seed" + std::to_string(seed))).string();
        sim::SimOptions o;
        o.table = config::resolve("tests", "calibration_survey");
        o.seed = static_cast<std::uint64_t>(seed);
        o.record_dir = run + "/log";
        sim::Simulation(o).run();
        nlohmann::json row = {{"seed", seed}};
        double c_error = 0.0, solve = 0.0;
        for (double minutes : {5.0, 10.0}) {
          const std::string calibrated = run + "/calibrated_" + std::to_string(static_cast<int>(minutes)) + ".yaml";
          Calibrated r;
          try {
            r = calibrate(o.record_dir, calibrated, minutes < 10.0 ? minutes * 60.0 : 0.0, "huber");
          } catch (const std::runtime_error& e) {
            fmt::print(stderr, "seed {}: {}\n", seed, e.what());
            return 1;
          }
          const std::string key = minutes < 10.0 ? "5min" : "10min";
          const LayoutError e = layout_error(r.beacons, truth);
          row["layout_error_m_" + key] = e.frame;
          row["layout_error_aligned_m_" + key] = e.aligned;
          row["seconds_" + key] = r.total_seconds;
          c_error = r.speed_of_sound / truth.speed_of_sound() - 1.0;
          solve = r.total_seconds;
        }
        row["speed_of_sound_relative_error"] = c_error;
        const double a = pads_rms(variant(run, "a_nominal", config::resolve("testbeds", "iss"), truth_path, seed));
        const double b = pads_rms(variant(run, "b_calibrated", run + "/calibrated_10.yaml", truth_path, seed));
        const double c = pads_rms(variant(run, "c_true", truth_path, truth_path, seed));
        row["pads_position_rms_m"] = {{"nominal", a}, {"calibrated", b}, {"true", c}};
        row["calibrated_over_true"] = b / c;
        row["calibrated_over_nominal"] = b / a;
        if (!*json)
          fmt::print("{:>4} {:>10.2f} mm {:>10.2f} mm {:>8.3f}% {:>9.2f} {:>7.2f} mm {:>7.2f} mm {:>7.2f} mm {:>7.2f} {:>7.2f}\n", seed,
                     1e3 * row["layout_error_m_5min"].get<double>(), 1e3 * row["layout_error_m_10min"].get<double>(),
                     100.0 * c_error, solve, 1e3 * a, 1e3 * b, 1e3 * c, b / c, b / a);
        if (!*json)
          fmt::print("      aligned: {:.2f} mm (5 min), {:.2f} mm (10 min)\n", 1e3 * row["layout_error_aligned_m_5min"].get<double>(),
                     1e3 * row["layout_error_aligned_m_10min"].get<double>());
        if (*echoes) {
          const auto s = static_cast<std::uint64_t>(seed);
          const double clean = survey_error(echo_survey(run, 0.0), s, run, "clean", "huber", truth);
          const std::string five = echo_survey(run, 0.05);
          const double robust = survey_error(five, s, run, "echo5", "huber", truth);
          const double plain = survey_error(five, s, run, "echo5_plain", "none", truth);
          echo_sq[0] += clean * clean;
          echo_sq[1] += robust * robust;
          echo_sq[2] += plain * plain;
          row["echoes"] = {{"layout_error_m_no_echoes", clean},
                           {"layout_error_m_5pct_huber", robust},
                           {"layout_error_m_5pct_no_robust_loss", plain},
                           {"huber_5pct_over_clean", robust / clean}};
          if (!*json)
            fmt::print("      echoes: none {:.2f} mm, 5 % {:.2f} mm ({:.2f}x), 5 % without a robust loss {:.2f} mm\n", 1e3 * clean,
                       1e3 * robust, robust / clean, 1e3 * plain);
        }
        out.push_back(row);
      }
      nlohmann::json doc = {{"runs", out}};
      if (*echoes) {
        const double n = *seeds;
        doc["echoes_rms_over_seeds_m"] = {{"no_echoes", std::sqrt(echo_sq[0] / n)},
                                          {"5pct_huber", std::sqrt(echo_sq[1] / n)},
                                          {"5pct_no_robust_loss", std::sqrt(echo_sq[2] / n)}};
        if (!*json)
          fmt::print("echoes, layout error RMS over the seeds: none {:.2f} mm, 5 % {:.2f} mm ({:.2f}x), 5 % without a robust "
                     "loss {:.2f} mm\n", 1e3 * std::sqrt(echo_sq[0] / n), 1e3 * std::sqrt(echo_sq[1] / n),
                     std::sqrt(echo_sq[1] / echo_sq[0]), 1e3 * std::sqrt(echo_sq[2] / n));
      }
      if (*json) fmt::print("{}\n", doc.dump(2));
      return 0;
    };
  });
}

}  // namespace spheres::app
