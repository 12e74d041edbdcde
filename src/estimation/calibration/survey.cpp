// Loading a survey's raw logs for sphere_calibrate: find the sensor logs, check each against the
// nominal layout, keep the wall-beacon receptions of every flash.
#include "spheres/calibration/survey.hpp"

#include <algorithm>
#include <filesystem>

#include "spheres/config/yaml_node.hpp"

namespace spheres::calibration {
namespace {

namespace fs = std::filesystem;
using record::RawLogError;

const nlohmann::json* find(const nlohmann::json& j, const char* key) {
  if (!j.is_object()) return nullptr;
  auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

std::string header_string(const record::RawLog& log, const char* key, const char* sub = nullptr) {
  const nlohmann::json* v = find(log.header, key);
  if (v && sub) v = find(*v, sub);
  if (!v || !v->is_string())
    throw RawLogError(log.path, 0, std::string("header: missing '") + key + (sub ? std::string(".") + sub : "") + "'");
  return v->get<std::string>();
}

// The log's nominal layout must be the one given: same name, beacons, slots (a layout changes
// nothing else the calibration needs).
void check_testbed(const record::RawLog& log, const Testbed& nominal) {
  const std::string text = header_string(log, "testbed", "yaml");
  Testbed logged;
  try {
    logged = parse_testbed(config::Node::load_string(text, log.path + " (header testbed)"));
  } catch (const config::ConfigError& e) {
    throw RawLogError(log.path, 0, std::string("header: embedded testbed does not parse: ") + e.what());
  }
  auto mismatch = [&](const std::string& what) {
    throw RawLogError(log.path, 0,
                      "the log was flown with testbed '" + logged.name + "', which does not match --testbed '" +
                          nominal.name + "' (" + nominal.source + "): " + what);
  };
  if (logged.name != nominal.name) mismatch("another name");
  if (logged.beacons.size() != nominal.beacons.size()) mismatch("another number of beacons");
  for (std::size_t j = 0; j < logged.beacons.size(); ++j) {
    const Beacon& a = logged.beacons[j];
    const Beacon& b = nominal.beacons[j];
    if (a.id != b.id || (a.position - b.position).norm() > 1e-9 || std::fabs(a.ping_delay - b.ping_delay) > 1e-12)
      mismatch("beacon " + std::to_string(b.id) + " differs");
  }
}

SphereLog read_sphere(const std::string& path, const Testbed& nominal, const SurveyOptions& opt, Survey& survey) {
  record::RawLog log = record::read_rawlog(path);
  const nlohmann::json* kind = find(log.header, "kind");
  if (!kind || !kind->is_string() || kind->get<std::string>() != "sensors")
    throw RawLogError(path, 0, "header: kind must be 'sensors' (this is not a sphere's sensor log)");
  const nlohmann::json* sphere = find(log.header, "sphere");
  if (!sphere || !sphere->is_number_integer() || sphere->get<int>() < 1 || sphere->get<int>() > hal::kMaxSpheres)
    throw RawLogError(path, 0, "header: sphere must be 1..3");
  check_testbed(log, nominal);

  SphereLog s;
  s.id = sphere->get<int>();
  s.path = path;
  s.vehicle_name = header_string(log, "vehicle", "name");
  if (!opt.vehicle.empty() && s.vehicle_name != opt.vehicle)
    throw RawLogError(path, 0, "the log was flown with vehicle '" + s.vehicle_name + "', which does not match --vehicle '" +
                                   opt.vehicle + "'");
  try {
    s.vehicle = parse_vehicle(config::Node::load_string(header_string(log, "vehicle", "yaml"), path + " (header vehicle)"));
  } catch (const config::ConfigError& e) {
    throw RawLogError(path, 0, std::string("header: embedded vehicle does not parse: ") + e.what());
  }
  if (const nlohmann::json* t = find(log.header, "air_temperature_c"); t && t->is_number()) {
    survey.air_temperature_c = t->get<double>();
  }
  if (const nlohmann::json* b = find(log.header, "bias_table"); b && b->is_string()) survey.bias_table_source = b->get<std::string>();
  if (const nlohmann::json* seed = find(log.header, "seed"); seed && seed->is_number_unsigned()) survey.seed = seed->get<std::uint64_t>();

  // The cut: everything before the first flash + max_seconds.
  const hal::Micros first = log.tof.empty() ? 0 : log.tof.front().flash_t_us;
  // (a quarter of the maximum: "end + a little" below cannot overflow)
  const hal::Micros end = opt.max_seconds > 0.0 ? first + static_cast<hal::Micros>(opt.max_seconds * 1e6)
                                                : std::numeric_limits<hal::Micros>::max() / 4;
  for (const hal::ImuSample& m : log.imu)
    if (m.t_us <= end + 200000) s.imu.push_back(m);  // a little past the last flash: its pings
  for (const record::TofRecord& f : log.tof) {
    if (f.flash_t_us > end) break;
    Flash fl;
    fl.t_us = f.flash_t_us;
    for (const record::Reception& r : f.receptions)
      if (r.tx < hal::kBeacons) fl.receptions.push_back(r);
    s.flashes.push_back(std::move(fl));
  }
  for (const record::ValveRecord& v : log.valves)
    if (v.issued_us <= end + 200000) s.valves.push_back(v);
  return s;
}

}  // namespace

Survey load_survey(const std::string& dir, const Testbed& nominal, const SurveyOptions& options) {
  Survey survey;
  survey.dir = dir;
  survey.nominal = nominal;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw RawLogError(dir, 0, "not a directory of raw logs (sphere_sim run --record DIR)");
  std::vector<std::string> paths;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string file = e.path().filename().string();  // sphereN.rawlog, N = 1..3
    if (file.size() != 14 || file.compare(0, 6, "sphere") != 0 || file.compare(7, 7, ".rawlog") != 0) continue;
    const int id = file[6] - '0';
    if (id < 1 || id > hal::kMaxSpheres) continue;
    if (options.sphere && id != *options.sphere) continue;
    paths.push_back(e.path().string());
  }
  std::sort(paths.begin(), paths.end());
  if (paths.empty())
    throw RawLogError(dir + "/sphere" + (options.sphere ? std::to_string(*options.sphere) : std::string("N")) + ".rawlog", 0,
                      "no such sensor log");
  for (const std::string& p : paths) survey.spheres.push_back(read_sphere(p, nominal, options, survey));
  for (const SphereLog& s : survey.spheres)
    if (s.flashes.size() > 1)
      survey.seconds = std::max(survey.seconds, 1e-6 * static_cast<double>(s.flashes.back().t_us - s.flashes.front().t_us));
  return survey;
}

}  // namespace spheres::calibration
