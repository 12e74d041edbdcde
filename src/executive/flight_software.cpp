#include "spheres/executive/flight_software.hpp"

#include <optional>
#include <stdexcept>
#include <string>

#include "spheres/config/documents.hpp"
#include "spheres/config/paths.hpp"

namespace spheres::exec {
namespace {

// The flight side reads the nominal test bed (core skips its plant-only sections).
Testbed load_nominal_testbed(const config::Node& ref, config::Documents* docs = nullptr) {
  return parse_testbed(config::load_document(config::resolve_reference(ref, "testbeds"), docs));
}

sci::SphereWorld world_of(const Testbed& tb, const VehicleModel& v) {
  return {tb.volume_min, tb.volume_max, 0.5 * v.shell_diameter, tb.gravity == GravityMode::Lab};
}

}  // namespace

std::map<int, sci::SphereWorld> flight_worlds(const config::Node& table) {
  const Testbed tb = load_nominal_testbed(table.at("testbed"));
  const VehicleModel nominal = load_vehicle(config::resolve_reference(table.at("vehicle"), "vehicles"));
  std::map<int, sci::SphereWorld> worlds;
  for (const config::Node& s : table.at("spheres").elements()) {
    const auto v = s.find("vehicle");
    worlds[s.at("id").as_int(1, 3)] = world_of(tb, v ? load_vehicle(config::resolve_reference(*v, "vehicles")) : nominal);
  }
  return worlds;
}

void FlightSoftware::prefetch(const config::Node& table, config::Documents& docs) {
  // Each name on its own: one that does not resolve (or a table not yet checked) stops only itself.
  auto ahead = [&docs](auto&& path_of) {
    try {
      const std::string path = path_of();
      if (!path.empty()) docs.prefetch(path);
    } catch (const std::exception&) {
    }
  };
  // The bias table first: the largest file (3 ms of yaml-cpp), needed first (parse_pads_config).
  ahead([&] {
    const std::optional<config::Node> pads = table.find("pads");
    return estimation::pads_bias_table_path(pads ? &*pads : nullptr);
  });
  ahead([&] { return config::resolve_reference(table.at("testbed"), "testbeds"); });
  ahead([&] { return config::resolve_reference(table.at("vehicle"), "vehicles"); });
  try {
    for (const config::Node& s : table.at("spheres").elements())
      ahead([&] {
        const auto v = s.find("vehicle");
        return v ? config::resolve_reference(*v, "vehicles") : std::string();
      });
  } catch (const std::exception&) {
  }
}

FlightSoftware::FlightSoftware(const config::Node& table, config::Documents* docs) {
  sci::register_builtin_modules(registry_);
  plan_ = std::make_unique<sci::Plan>(sci::parse_table(table, registry_, plugins_));
  pads_ = table.has("pads") ? estimation::parse_pads_config(table.at("pads"), docs) : estimation::default_pads_config(docs);
  testbed_ = load_nominal_testbed(table.at("testbed"), docs);
  const VehicleModel nominal = load_vehicle(config::resolve_reference(table.at("vehicle"), "vehicles"), docs);
  for (const config::Node& s : table.at("spheres").elements()) {
    const int id = s.at("id").as_int(1, 3);
    const auto v = s.find("vehicle");
    vehicles_.emplace(id, v ? load_vehicle(config::resolve_reference(*v, "vehicles"), docs) : nominal);
  }
  std::map<int, sci::SphereWorld> worlds;
  for (const auto& [id, v] : vehicles_) worlds[id] = world_of(testbed_, v);
  sci::check_plan(*plan_, worlds);
}

const sci::SpherePlan& FlightSoftware::sphere(int id) const {
  const sci::SpherePlan* sp = plan_->sphere(id);
  if (!sp) throw std::out_of_range("sphere " + std::to_string(id) + " is not in table " + plan_->source());
  return *sp;
}

const VehicleModel& FlightSoftware::vehicle(int id) const {
  const auto it = vehicles_.find(id);
  if (it == vehicles_.end()) throw std::out_of_range("sphere " + std::to_string(id) + " is not in table " + plan_->source());
  return it->second;
}

std::vector<int> FlightSoftware::sphere_ids() const {
  std::vector<int> ids;
  for (const sci::SpherePlan& s : plan_->spheres()) ids.push_back(s.id);
  return ids;
}

VehicleSetup FlightSoftware::setup(int id) const {
  const sci::SpherePlan& sp = sphere(id);
  VehicleSetup vs;
  vs.id = id;
  // 4.3.10 rule 3: one PADS master. The table loader has settled who (a lone sphere always is;
  // of several, exactly one must be named), so the plan's word is final.
  vs.pads_master = sp.pads_master;
  vs.control_frequency = sp.init.control_frequency;
  vs.global_period = pads_.global_rate > 0.0 ? 1.0 / pads_.global_rate : 0.0;
  vs.participants = plan_->participants();
  // Flight software starts from what the table says (init), never from the truth.
  vs.initial_estimate.position = sp.init.position.value_or(0.5 * (testbed_.volume_min + testbed_.volume_max));
  if (sp.init.attitude) vs.initial_estimate.attitude = *sp.init.attitude;
  vs.model = &vehicle(id);
  vs.testbed = &testbed_;
  vs.pads = pads_;
  return vs;
}

std::unique_ptr<SciProgram> FlightSoftware::make_program(int id) const {
  sphere(id);  // a clear error for a sphere not in the table
  return std::make_unique<SciProgram>(*plan_, id, registry_);
}

int FlightSoftware::tests_expected(int id) const {
  const sci::SpherePlan& sp = sphere(id);
  int n = 0;
  for (const sci::GroundCommand& g : plan_->ground())
    if (g.cmd == sci::GroundCommandType::BeginTest && sp.test(g.test)) ++n;
  return n;
}

}  // namespace spheres::exec
