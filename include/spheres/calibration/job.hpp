// One calibration from files to files, as sphere_calibrate runs it (and `sphere_sim bench
// calibration`): resolve the nominal testbed, read the survey's logs, pick the bias table, solve,
// write the calibrated testbed and the report.
#pragma once

#include <string>

#include "spheres/calibration/calibrate.hpp"
#include "spheres/calibration/survey.hpp"

namespace spheres::calibration {

/// Exit codes of sphere_calibrate.
constexpr int kExitCalibrated = 0;
constexpr int kExitSolverFailed = 1;
constexpr int kExitBadInput = 2;
constexpr int kExitUnobservable = 3;

struct Job {
  std::string log_dir;
  std::string testbed;        ///< nominal: a shipped testbed's name or a file's path
  std::string out;            ///< calibrated testbed YAML (empty: not written)
  std::string report_dir;     ///< empty: no report
  /// The flight software's range-bias table: empty = the one the logs name (else the shipped
  /// one), "none" = no correction, or a name under config/pads / a path.
  std::string bias_table;
  std::string plot_script;    ///< apps/plot_calibration.py (empty: no PNG)
  SurveyOptions survey;
  CalibrationOptions options;
};

struct JobResult {
  Survey survey;
  CalibrationResult result;
  std::string testbed_path;   ///< the nominal file used
  std::string png;            ///< the plot, when made
  std::string plot_problem;   ///< why there is no plot
  int exit_code = kExitCalibrated;
};

/// Throws config::ConfigError (incl. record::RawLogError) for bad input; files are written only for
/// a calibrated survey (never half a result: an unobservable survey writes the report only).
JobResult run_job(const Job& job);

}  // namespace spheres::calibration
