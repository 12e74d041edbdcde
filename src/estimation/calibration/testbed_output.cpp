#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/core.h>

#include "spheres/calibration/output.hpp"

namespace spheres::calibration {
namespace {

// Top-level blocks of a YAML file as text: a key line and everything indented (or commented)
// under it, so comments and layout survive the copy.
std::string top_level_block(const std::string& text, const std::string& key) {
  std::istringstream in(text);
  std::string line, out;
  bool inside = false;
  while (std::getline(in, line)) {
    const bool top = !line.empty() && line[0] != ' ' && line[0] != '#' && line[0] != '\t';
    if (top) inside = line.compare(0, key.size() + 1, key + ":") == 0;
    if (inside) out += line + "\n";
  }
  return out;
}

std::string num(double x) { return fmt::format("{}", x); }  // shortest text that reads back the same double

}  // namespace

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error(path + ": cannot write: " + std::strerror(errno));
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the finished file into place: " + ec.message());
  }
}

std::string calibrated_testbed_yaml(const std::string& nominal_path, const Testbed& nominal, const CalibrationResult& r,
                                    const Survey& survey, const CalibrationOptions& opt) {
  std::ifstream in(nominal_path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::string y;
  y += "# Calibrated layout of testbed '" + nominal.name + "' written by sphere_calibrate (offline beacon calibration,\n";
  y += "# docs/DESIGN.md section 8) from the survey logs in " + survey.dir + ". Beacon positions, timing offsets and the\n";
  y += "# speed of sound are the batch smoother's; covariance is each position's 3x3 1-sigma^2 [m^2] in the gauge\n";
  y += "# that holds the layout's centroid and orientation to the nominal file's (" + nominal_path + ").\n";
  y += "# Everything else is copied from the nominal file.\n";
  y += "format: spheres-testbed/1\n";
  y += "name: " + nominal.name + "\n";
  y += top_level_block(text, "gravity");
  y += top_level_block(text, "volume");
  y += "temperature: " + num(r.anchor_temperature_c) + "   # degC, the scale anchor of the calibration\n";
  y += "speed_of_sound: " + num(r.speed_of_sound) + "   # m/s, calibrated (1-sigma " + num(r.speed_of_sound_sigma) + ")\n";
  y += "beacons:\n";
  for (std::size_t j = 0; j < r.beacons.size(); ++j) {
    const BeaconResult& b = r.beacons[j];
    const Beacon& n = nominal.beacons[j];
    const Mat3& c = b.covariance;
    y += fmt::format("  - {{id: {}, position: [{}, {}, {}], pointing: [{}, {}, {}], ping_delay: {}, timing_offset: {},\n", b.id,
                     num(b.calibrated.x()), num(b.calibrated.y()), num(b.calibrated.z()), num(n.pointing.x()),
                     num(n.pointing.y()), num(n.pointing.z()), num(n.ping_delay), num(b.timing_offset));
    y += fmt::format("     covariance: [[{}, {}, {}], [{}, {}, {}], [{}, {}, {}]]}}\n", num(c(0, 0)), num(c(0, 1)),
                     num(c(0, 2)), num(c(1, 0)), num(c(1, 1)), num(c(1, 2)), num(c(2, 0)), num(c(2, 1)), num(c(2, 2)));
  }
  y += top_level_block(text, "sphere_ping_delays");
  y += top_level_block(text, "table");
  y += top_level_block(text, "ultrasound");
  y += top_level_block(text, "radio");
  y += "calibration:\n";
  y += "  tool: sphere_calibrate\n";
  y += "  log: " + survey.dir + "\n";
  y += fmt::format("  seconds: {}\n  flashes: {}\n  receptions: {}\n  echoes_dropped: {}\n", num(survey.seconds), r.flashes,
                   r.receptions, r.outliers);
  y += fmt::format("  residual_rms_m: {}\n  loss: {}\n", num(r.rms_after), loss_name(opt.loss));
  y += "  gauge: centroid and orientation of the nominal layout\n";
  y += fmt::format("  scale: {}\n", opt.distances.empty() ? "air temperature " + num(r.anchor_temperature_c) + " degC, 1-sigma " +
                                                               num(opt.temperature_sigma_c)
                                                         : std::string("measured beacon distances"));
  return y;
}

}  // namespace spheres::calibration
