#include "spheres/calibration/job.hpp"

#include <filesystem>

#include "spheres/calibration/output.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/estimation/pads_config.hpp"

namespace spheres::calibration {

JobResult run_job(const Job& job) {
  JobResult out;
  out.testbed_path = config::resolve("testbeds", job.testbed);
  const Testbed nominal = load_testbed(out.testbed_path);
  out.survey = load_survey(job.log_dir, nominal, job.survey);

  CalibrationOptions opt = job.options;
  std::string table = job.bias_table;
  if (table.empty()) {
    table = out.survey.bias_table_source;
    if (table.empty() || !std::filesystem::is_regular_file(table)) table = "bias_table";
  }
  if (table != "none") opt.bias_table = estimation::load_bias_table(config::resolve("pads", table));

  try {
    out.result = calibrate(out.survey, opt);
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(config::Location{job.log_dir, 0, 0}, "", e.what());
  }
  const CalibrationResult& r = out.result;
  out.exit_code = r.ok ? kExitCalibrated : !r.unobservable.empty() ? kExitUnobservable : kExitSolverFailed;
  if (!job.report_dir.empty()) out.png = write_report(job.report_dir, r, out.survey, opt, job.plot_script, out.plot_problem);
  if (r.ok && !job.out.empty()) {
    const std::filesystem::path parent = std::filesystem::path(job.out).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    write_file_atomically(job.out, calibrated_testbed_yaml(out.testbed_path, nominal, r, out.survey, opt));
  }
  return out;
}

}  // namespace spheres::calibration
