// sphere_calibrate LOG_DIR --testbed NOMINAL --out CALIBRATED.yaml [--report DIR] [--max-seconds S] ...
// Offline beacon calibration (docs/DESIGN.md §8; src/estimation/calibration/README.md): reads the raw
// session logs a survey recorded (sphere_sim run TABLE --record LOG_DIR), solves the batch smoother
// for the beacon layout, its timing offsets and the speed of sound, and writes a testbed file in
// the shipped format with each beacon's covariance, plus a report.
// Exit: 0 calibrated; 1 the solver failed; 2 bad input (one located line: file, line or record
// byte offset); 3 the survey does not observe the layout (the beacons are named, no file written).
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "finite_options.hpp"
#include "spheres/calibration/job.hpp"
#include "spheres/config/yaml_node.hpp"

#ifndef SPHERES_PLOT_CALIBRATION
#error "SPHERES_PLOT_CALIBRATION must be defined by the build"
#endif

namespace {

using namespace spheres::calibration;

// The plot script: installed next to the config (P/share/spheres), else the source tree's.
std::string plot_script() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / "share" / "spheres" / "plot_calibration.py";
    if (std::filesystem::is_regular_file(installed, ec)) return installed.string();
  }
  return SPHERES_PLOT_CALIBRATION;
}

KnownDistance parse_distance(const std::string& text) {
  KnownDistance d;
  std::vector<double> v;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = text.find(',', start);
    const std::string part = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    std::size_t used = 0;
    double x = 0.0;
    try {
      x = std::stod(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != part.size()) throw CLI::ValidationError("--distance", "expected A,B,METRES[,SIGMA], got '" + text + "'");
    v.push_back(x);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (v.size() < 3 || v.size() > 4) throw CLI::ValidationError("--distance", "expected A,B,METRES[,SIGMA], got '" + text + "'");
  d.a = static_cast<int>(v[0]);
  d.b = static_cast<int>(v[1]);
  d.distance = v[2];
  if (v.size() == 4) d.sigma = v[3];
  return d;
}

void print(const JobResult& j, const Job& job) {
  const CalibrationResult& r = j.result;
  fmt::print("survey {}: {:.0f} s, {} flashes, {} receptions; problem {} residual blocks, {} parameters\n", j.survey.dir,
             j.survey.seconds, r.flashes, r.receptions, r.residual_blocks, r.parameters);
  int iterations = 0;
  for (const PassFigures& p : r.passes) iterations += p.iterations;
  fmt::print("solved in {:.2f} s ({} iterations, {:.0f} ms each; covariance {:.2f} s; {:.2f} % of the session)\n",
             r.solve_seconds, iterations, r.ms_per_iteration, r.covariance_seconds,
             j.survey.seconds > 0 ? 100.0 * r.total_seconds / j.survey.seconds : 0.0);
  fmt::print("speed of sound {:.3f} m/s (1-sigma {:.3f}); range residual RMS {:.2f} mm before, {:.2f} mm after; {} echoes dropped\n",
             r.speed_of_sound, r.speed_of_sound_sigma, r.rms_before * 1e3, r.rms_after * 1e3, r.outliers);
  fmt::print("{:>6} {:>12} {:>12} {:>14}\n", "beacon", "|corr| [mm]", "1sigma [mm]", "offset [us]");
  for (const BeaconResult& b : r.beacons)
    fmt::print("{:>6} {:>12.2f} {:>12.3f} {:>8.2f}+-{:<4.2f}{}\n", b.id, (b.calibrated - b.nominal).norm() * 1e3,
               b.sigma * 1e3, b.timing_offset * 1e6, b.timing_offset_sigma * 1e6, b.observable ? "" : "  UNOBSERVABLE");
  if (r.ok && !job.out.empty()) fmt::print("calibrated testbed: {}\n", job.out);
  if (!job.report_dir.empty())
    fmt::print("report: {}/report.txt{}\n", job.report_dir, j.png.empty() ? " (no plot: " + j.plot_problem + ")" : ", " + j.png);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"offline beacon calibration: solve a survey's raw logs for the beacon layout (Ceres batch smoother)",
               "sphere_calibrate"};
  Job job;
  std::string loss = "huber";
  std::vector<std::string> distances;
  bool no_imu = false, quiet = false;
  double temperature = 0.0;
  int sphere = 0;
  app.add_option("log_dir", job.log_dir, "folder with sphereN.rawlog (sphere_sim run TABLE --record DIR)")->required();
  app.add_option("--testbed", job.testbed, "nominal layout the survey was flown with: a testbed name or file")->required();
  app.add_option("--out", job.out, "calibrated testbed file to write")->required();
  app.add_option("--report", job.report_dir, "folder for report.json, report.txt, residuals.csv, calibration.png");
  app.add_option("--max-seconds", job.survey.max_seconds, "use only the first S seconds of the logs")->check(CLI::PositiveNumber);
  auto* sphere_opt = app.add_option("--sphere", sphere, "only this sphere's log (default: every sphereN.rawlog)")->check(CLI::Range(1, 3));
  app.add_option("--vehicle", job.survey.vehicle, "refuse logs flown with another vehicle (its name, e.g. flight)");
  app.add_option("--loss", loss, "robust loss against echoes")->check(CLI::IsMember({"huber", "cauchy", "none"}));
  app.add_option("--loss-scale", job.options.loss_scale, "robust beyond this many range sigmas")->check(CLI::PositiveNumber);
  app.add_option("--range-sigma", job.options.range_sigma, "1-sigma ranging noise [m]")->check(CLI::Range(1e-5, 0.1));
  auto* t_opt = app.add_option("--temperature", temperature, "air temperature [degC] anchoring the scale (default: the logs')")
                    ->check(CLI::Range(-40.0, 60.0));
  app.add_option("--temperature-sigma", job.options.temperature_sigma_c,
                 "0 (default): hold the speed of sound at c(T); > 0: estimate it with a prior of this 1-sigma [degC]")
      ->check(CLI::Range(0.0, 20.0));
  app.add_option("--distance", distances, "a measured beacon distance A,B,METRES[,SIGMA] anchoring the scale (repeatable)");
  app.add_option("--bias-table", job.bias_table, "PADS range-bias table: name, path or none (default: the one the logs name)");
  app.add_option("--max-iterations", job.options.max_iterations, "per pass")->check(CLI::Range(1, 1000));
  app.add_option("--threads", job.options.threads, "solver threads")->check(CLI::Range(1, 64));
  app.add_flag("--no-imu", no_imu, "solve each flash's pose alone (no IMU ties)");
  app.add_flag("--quiet", quiet, "no progress lines");
  spheres::cli::refuse_non_finite(app);
  try {
    app.parse(argc, argv);
    for (const std::string& d : distances) job.options.distances.push_back(parse_distance(d));
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }
  job.options.loss = loss == "none" ? Loss::None : loss == "cauchy" ? Loss::Cauchy : Loss::Huber;
  job.options.imu = !no_imu;
  if (*t_opt) job.options.temperature_c = temperature;
  if (*sphere_opt) job.survey.sphere = sphere;
  job.plot_script = plot_script();
  if (!quiet) job.options.progress = [](const std::string& line) { fmt::print(stderr, "{}\n", line); };
  try {
    const JobResult j = run_job(job);
    print(j, job);
    if (!j.result.ok) {
      std::string names;
      for (int id : j.result.unobservable) names += (names.empty() ? "" : ", ") + std::to_string(id);
      fmt::print(stderr, "error: {}: not calibrated: {}{}\n", job.log_dir, j.result.message,
                 names.empty() ? "" : " (unobservable beacons: " + names + ")");
    }
    return j.exit_code;
  } catch (const spheres::config::ConfigError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return kExitSolverFailed;
  }
}
