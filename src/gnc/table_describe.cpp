// A loaded Plan printed for people (sphere_sim validate --describe): the ground script, each
// sphere's tests and maneuvers with their source lines, and every module with its parameters
// (defaults included, with units).
#include <sstream>

#include "table_loader.hpp"

namespace spheres::sci {

const char* ground_command_name(GroundCommandType c) {
  switch (c) {
    case GroundCommandType::PowerOn: return "power_on";
    case GroundCommandType::Enable: return "enable";
    case GroundCommandType::BeginTest: return "begin_test";
    case GroundCommandType::Abort: return "abort";
    case GroundCommandType::PowerOff: return "power_off";
  }
  return "?";
}

std::string format_param(const ParamValue& v, const ParamDecl* d) {
  const std::string unit = d && !d->unit.empty() ? " " + d->unit : "";
  auto list = [&](bool as_bool) {
    std::vector<std::string> parts;
    for (double x : v.numbers) parts.push_back(as_bool ? (x != 0.0 ? "true" : "false") : config::format_number(x));
    return "[" + table::join(parts) + "]";
  };
  switch (v.type) {
    case ParamType::Choice: return v.text;
    case ParamType::Maneuver: {
      const int k = static_cast<int>(v.numbers.empty() ? 0 : v.numbers[0]);
      if (k == kNextManeuver) return "next";
      const std::string n = std::to_string(k);
      return v.text == n || v.text.empty() ? n : n + " ('" + v.text + "')";
    }
    case ParamType::Flags: return list(true);
    case ParamType::Vector:
    case ParamType::Quaternion:
    case ParamType::IntegerList:
    case ParamType::SphereList: return list(false) + unit;
    default: return (v.numbers.empty() ? std::string("?") : config::format_number(v.numbers[0])) + unit;
  }
}

std::string describe(const Plan& plan) {
  std::ostringstream o;
  o << "plan '" << plan.name() << "' from " << plan.source() << "\n";
  o << "plugins:";
  if (plan.plugins().empty()) o << " none";
  for (const std::string& p : plan.plugins()) o << "\n  " << p;
  o << "\nground:";
  if (plan.ground().empty()) o << " none";
  for (const GroundCommand& g : plan.ground()) {
    o << "\n  " << config::format_number(g.at) << " s  " << ground_command_name(g.cmd);
    if (g.cmd == GroundCommandType::BeginTest) o << " " << g.test;
  }
  o << "\n";
  for (const SpherePlan& s : plan.spheres()) {
    o << "sphere " << s.id << (s.pads_master ? " (PADS master)" : "") << ": control frequency "
      << s.init.control_frequency << " Hz";
    if (s.init.position) o << ", initial position [" << config::format_number(s.init.position->x()) << ", " << config::format_number(s.init.position->y())
                           << ", " << config::format_number(s.init.position->z()) << "] m";
    o << "\n";
    for (const TestPlan& t : s.tests) {
      o << "  test " << t.number << ": " << t.maneuvers.size() << " maneuver" << (t.maneuvers.size() == 1 ? "" : "s") << "\n";
      for (const ManeuverPlan& m : t.maneuvers) {
        o << "    maneuver " << m.number << " '" << m.name << "'" << table::bindings_note(m.bindings) << "  ["
          << m.location.str() << "]\n";
        for (const ModuleSpec& spec : m.modules) {
          if (!spec.info) {
            o << "      " << spec.name << " (from a plugin, not loaded: not checked)\n";
            continue;
          }
          o << "      " << spec.name << " (" << kind_name(spec.kind) << ")";
          for (const ParamValue& v : spec.params.values()) {
            const ParamDecl* d = nullptr;
            for (const ParamDecl& pd : spec.info->params)
              if (pd.name == v.name) d = &pd;
            o << "  " << v.name << "=" << format_param(v, d);
          }
          o << "\n";
        }
      }
    }
  }
  return o.str();
}

}  // namespace spheres::sci
