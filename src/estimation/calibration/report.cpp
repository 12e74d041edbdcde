#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <fmt/core.h>

#include "spheres/calibration/output.hpp"

namespace spheres::calibration {
namespace {

constexpr double kBinMm = 0.5;     // histogram bin width [mm]
constexpr double kHalfSpanMm = 30.0;  // histograms cover ±30 mm; the rest is counted as "beyond"

nlohmann::json stats(const std::vector<double>& r) {
  std::vector<double> a;
  a.reserve(r.size());
  for (double x : r) a.push_back(std::fabs(x));
  std::sort(a.begin(), a.end());
  auto pct = [&](double p) { return a.empty() ? 0.0 : a[std::min(a.size() - 1, static_cast<std::size_t>(p / 100.0 * static_cast<double>(a.size())))]; };
  double sum = 0.0, sum_in = 0.0;
  std::size_t in = 0;
  for (double x : r) {
    sum += x * x;
    if (std::fabs(x) <= kHalfSpanMm * 1e-3) {
      sum_in += x * x;
      ++in;
    }
  }
  return {{"count", r.size()},
          {"rms_m", r.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(r.size()))},
          {"rms_within_30mm_m", in ? std::sqrt(sum_in / static_cast<double>(in)) : 0.0},
          {"abs_p50_m", pct(50)},
          {"abs_p95_m", pct(95)},
          {"abs_p99_m", pct(99)},
          {"beyond_30mm", r.size() - in}};
}

std::vector<std::size_t> histogram(const std::vector<double>& r) {
  const auto bins = static_cast<std::size_t>(2.0 * kHalfSpanMm / kBinMm);
  std::vector<std::size_t> h(bins, 0);
  for (double x : r) {
    const double mm = x * 1e3 + kHalfSpanMm;
    if (mm < 0.0 || mm >= 2.0 * kHalfSpanMm) continue;
    ++h[static_cast<std::size_t>(mm / kBinMm)];
  }
  return h;
}

}  // namespace

nlohmann::json report_json(const CalibrationResult& r, const Survey& survey, const CalibrationOptions& opt) {
  nlohmann::json j;
  j["ok"] = r.ok;
  j["message"] = r.message;
  j["unobservable_beacons"] = r.unobservable;
  j["survey"] = {{"dir", survey.dir}, {"spheres", survey.spheres.size()}, {"seconds", survey.seconds}, {"seed", survey.seed}};
  nlohmann::json passes = nlohmann::json::array();
  for (const PassFigures& p : r.passes)
    passes.push_back({{"iterations", p.iterations}, {"seconds", p.seconds}, {"initial_cost", p.initial_cost},
                      {"final_cost", p.final_cost}, {"termination", p.termination}});
  j["problem"] = {{"flashes", r.flashes},
                  {"receptions", r.receptions},
                  {"residual_blocks", r.residual_blocks},
                  {"parameter_blocks", r.parameter_blocks},
                  {"parameters", r.parameters},
                  {"echoes_dropped", r.outliers},
                  {"linear_solver", "SPARSE_NORMAL_CHOLESKY"},
                  {"loss", loss_name(opt.loss)},
                  {"loss_scale_sigmas", opt.loss_scale},
                  {"range_sigma_m", opt.range_sigma},
                  {"imu_ties", opt.imu},
                  {"passes", passes}};
  j["speed"] = {{"solve_seconds", r.solve_seconds},
                {"covariance_seconds", r.covariance_seconds},
                {"total_seconds", r.total_seconds},
                {"ms_per_iteration", r.ms_per_iteration},
                {"fraction_of_session", survey.seconds > 0 ? r.total_seconds / survey.seconds : 0.0}};
  j["speed_of_sound"] = {{"calibrated_m_s", r.speed_of_sound},
                         {"sigma_m_s", r.speed_of_sound_sigma},
                         {"anchor_temperature_c", r.anchor_temperature_c},
                         {"from_anchor_m_s", speed_of_sound_at(r.anchor_temperature_c)},
                         {"nominal_m_s", survey.nominal.speed_of_sound()}};
  nlohmann::json beacons = nlohmann::json::array();
  for (const BeaconResult& b : r.beacons) {
    const Vec3 d = b.calibrated - b.nominal;
    beacons.push_back({{"id", b.id},
                       {"nominal_m", {b.nominal.x(), b.nominal.y(), b.nominal.z()}},
                       {"calibrated_m", {b.calibrated.x(), b.calibrated.y(), b.calibrated.z()}},
                       {"correction_m", {d.x(), d.y(), d.z()}},
                       {"correction_norm_m", d.norm()},
                       {"sigma_m", {std::sqrt(b.covariance(0, 0)), std::sqrt(b.covariance(1, 1)), std::sqrt(b.covariance(2, 2))}},
                       {"sigma_max_m", b.sigma},
                       {"timing_offset_s", b.timing_offset},
                       {"timing_offset_sigma_s", b.timing_offset_sigma},
                       {"receptions", b.receptions},
                       {"observable", b.observable}});
  }
  j["beacons"] = beacons;
  j["biases"] = {{"gyro_rad_s", {r.gyro_bias.x(), r.gyro_bias.y(), r.gyro_bias.z()}},
                 {"accel_m_s2", {r.accel_bias.x(), r.accel_bias.y(), r.accel_bias.z()}}};
  j["residuals"] = {{"before", stats(r.residuals_before)}, {"after", stats(r.residuals_after)}};
  j["histogram"] = {{"bin_mm", kBinMm},
                    {"from_mm", -kHalfSpanMm},
                    {"before", histogram(r.residuals_before)},
                    {"after", histogram(r.residuals_after)}};
  return j;
}

std::string write_report(const std::string& dir, const CalibrationResult& r, const Survey& survey,
                         const CalibrationOptions& opt, const std::string& plot_script, std::string& why) {
  std::filesystem::create_directories(dir);
  const nlohmann::json j = report_json(r, survey, opt);
  write_file_atomically(dir + "/report.json", j.dump(2) + "\n");

  std::string t;
  t += fmt::format("beacon calibration of testbed '{}' from {} ({:.0f} s, {} flashes, {} receptions)\n", survey.nominal.name,
                   survey.dir, survey.seconds, r.flashes, r.receptions);
  t += fmt::format("problem: {} residual blocks, {} parameter blocks, {} parameters; {} echoes dropped\n", r.residual_blocks,
                   r.parameter_blocks, r.parameters, r.outliers);
  int iterations = 0;
  for (const PassFigures& p : r.passes) iterations += p.iterations;
  t += fmt::format("solve: {:.2f} s ({} iterations, {:.0f} ms each), covariance {:.2f} s, total {:.2f} s\n", r.solve_seconds,
                   iterations, r.ms_per_iteration, r.covariance_seconds, r.total_seconds);
  t += fmt::format("speed of sound: {:.3f} m/s (1-sigma {:.3f}; anchor {:.2f} degC gives {:.3f}; nominal {:.3f})\n",
                   r.speed_of_sound, r.speed_of_sound_sigma, r.anchor_temperature_c, speed_of_sound_at(r.anchor_temperature_c),
                   survey.nominal.speed_of_sound());
  t += fmt::format("{:>6} {:>30} {:>12} {:>10} {:>12} {:>11}\n", "beacon", "correction [mm]", "|corr| [mm]", "1sigma [mm]",
                   "offset [us]", "receptions");
  for (const BeaconResult& b : r.beacons) {
    const Vec3 d = (b.calibrated - b.nominal) * 1e3;
    t += fmt::format("{:>6} {:>9.2f} {:>9.2f} {:>9.2f} {:>12.2f} {:>10.3f} {:>7.2f}+-{:<4.2f} {:>11}{}\n", b.id, d.x(), d.y(), d.z(),
                     d.norm(), b.sigma * 1e3, b.timing_offset * 1e6, b.timing_offset_sigma * 1e6, b.receptions,
                     b.observable ? "" : "  UNOBSERVABLE");
  }
  t += fmt::format("range residual RMS: {:.2f} mm before (nominal layout), {:.2f} mm after\n", r.rms_before * 1e3,
                   r.rms_after * 1e3);
  if (!r.ok) t += "NOT CALIBRATED: " + r.message + "\n";
  write_file_atomically(dir + "/report.txt", t);

  std::string csv = "bin_center_mm,before,after\n";
  const auto before = j["histogram"]["before"].get<std::vector<std::size_t>>();
  const auto after = j["histogram"]["after"].get<std::vector<std::size_t>>();
  for (std::size_t i = 0; i < before.size(); ++i)
    csv += fmt::format("{},{},{}\n", -kHalfSpanMm + (static_cast<double>(i) + 0.5) * kBinMm, before[i], after[i]);
  write_file_atomically(dir + "/residuals.csv", csv);

  if (plot_script.empty()) {
    why = "no plot script";
    return "";
  }
  // Debian's interpreter, the one with python3-matplotlib (another python3 may come first in PATH).
  const std::string python = std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = python + " '" + plot_script + "' '" + dir + "' >/dev/null 2>&1";
  if (std::system(cmd.c_str()) != 0 || !std::filesystem::exists(dir + "/calibration.png")) {
    why = python + " " + plot_script + " failed (python3-matplotlib missing?)";
    return "";
  }
  return dir + "/calibration.png";
}

}  // namespace spheres::calibration
