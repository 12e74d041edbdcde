// What sphere_calibrate writes: the calibrated testbed file (the shipped spheres-testbed/1 format,
// with each beacon's timing offset and 3×3 covariance and the measured speed of sound) and the
// report (report.json, report.txt, residual histograms before and after, a PNG plot).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "spheres/calibration/calibrate.hpp"

namespace spheres::calibration {

/// The calibrated layout as a testbed document. Volume, gravity, the spheres' slots, the lab table
/// and the plant-only sections (ultrasound, radio) are copied from the nominal file's text.
std::string calibrated_testbed_yaml(const std::string& nominal_path, const Testbed& nominal,
                                    const CalibrationResult& result, const Survey& survey,
                                    const CalibrationOptions& options);

/// Writes `text` to `path` through a temporary file renamed into place; throws std::runtime_error
/// naming the file when any write, flush or close fails.
void write_file_atomically(const std::string& path, const std::string& text);

/// The figures of a calibration: problem size, speed, per-beacon correction and 1σ, residual
/// statistics and histograms (before / after).
nlohmann::json report_json(const CalibrationResult& result, const Survey& survey, const CalibrationOptions& options);

/// report.json, report.txt, residuals.csv (histogram bins) in `dir`, then the PNG
/// (calibration.png) by `python3 plot_script dir` when plot_script is not empty. Returns the PNG's
/// path, or an empty string with `why` set when the plot could not be made.
std::string write_report(const std::string& dir, const CalibrationResult& result, const Survey& survey,
                         const CalibrationOptions& options, const std::string& plot_script, std::string& why);

}  // namespace spheres::calibration
