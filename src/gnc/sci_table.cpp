// Maneuver tables → Plan (DESIGN.md §4 "Maneuver table format"; the maneuver list rules of
// 4.3.8 and the init_gsp rules of 4.3.10).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "sci_expression.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plugin.hpp"
#include "spheres/sci/plugin_boundary.hpp"
#include "spheres/sci/plugin_policy.hpp"
#include "spheres/config/table_keys.hpp"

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

std::uint8_t Plan::participants() const {
  std::uint8_t m = 0;
  for (const SpherePlan& s : spheres_) m = static_cast<std::uint8_t>(m | sphere_bit(s.id));
  return m;
}

int Plan::pads_master() const {
  for (const SpherePlan& s : spheres_)
    if (s.pads_master) return s.id;
  return spheres_.empty() ? 0 : spheres_.front().id;
}

namespace {

using config::ConfigError;
using config::Location;
using config::Node;
using detail::Bindings;

std::string num(double x) {
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string hint(const std::string& name, const std::vector<std::string>& known) {
  const auto near = config::nearest_names(name, known);
  return near.empty() ? "" : " (did you mean " + join(near, " or ") + "?)";
}

std::string bindings_note(const Bindings& b) {
  if (b.empty()) return "";
  std::vector<std::string> parts;
  for (const auto& [k, v] : b) parts.push_back(k + " = " + num(v));
  return " (with " + join(parts) + ")";
}

Location mark_location(const Node& parent, const YAML::Mark& m) {
  Location loc{parent.file(), 0, 0};
  if (m.line >= 0) {
    loc.line = m.line + 1;
    loc.column = m.column + 1;
  }
  return loc;
}

std::string child_path(const Node& parent, const std::string& key) {
  return parent.path().empty() ? key : parent.path() + "." + key;
}

/// Key → (value node, location of the key) of a map, in file order, rejecting repeated keys.
struct Entry {
  std::string key;
  Node value;
  Location key_location;
};
std::vector<Entry> map_entries(const Node& map) {
  std::vector<Entry> out;
  const auto values = map.entries();
  std::size_t i = 0;
  for (auto it = map.yaml().begin(); it != map.yaml().end(); ++it, ++i) {
    Entry e{it->first.Scalar(), values[i].second, mark_location(map, it->first.Mark())};
    for (const Entry& prev : out)
      if (prev.key == e.key) throw ConfigError(e.key_location, child_path(map, e.key), "key '" + e.key + "' appears twice");
    out.push_back(std::move(e));
  }
  return out;
}

bool is_expression(const std::string& s) { return s.size() >= 3 && s.compare(0, 2, "${") == 0 && s.back() == '}'; }

/// A number, or a "${...}" expression of the bindings, checked against [lo, hi].
double read_number(const Node& n, const Bindings& b, double lo, double hi, bool lo_open) {
  const config::Range range{lo, hi, !lo_open, true};
  if (n.is_scalar()) {
    const std::string s = n.yaml().Scalar();
    if (is_expression(s)) {
      double x = 0.0;
      try {
        x = detail::evaluate(s.substr(2, s.size() - 3), b);
      } catch (const std::invalid_argument& e) {
        n.fail("bad expression '" + s + "': " + e.what() + bindings_note(b));
      }
      if (!range.contains(x)) n.fail("value " + num(x) + " of '" + s + "' is out of range " + range.str() + bindings_note(b));
      return x;
    }
    if (s.find("${") != std::string::npos) n.fail("an expression must be the whole value, as \"${...}\", got '" + s + "'");
  }
  return n.as_double(range);
}

int read_integer(const Node& n, const Bindings& b, double lo, double hi) {
  const double x = read_number(n, b, -1e300, 1e300, false);
  if (std::fabs(x - std::round(x)) > 1e-9) n.fail("expected an integer, got " + num(x));
  if (x < lo || x > hi) n.fail("value " + num(x) + " is out of range [" + num(lo) + ", " + num(hi) + "]");
  return static_cast<int>(std::lround(x));
}

std::string interpolate(const Node& n, const std::string& text, const Bindings& b) {
  std::string out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t open = text.find("${", pos);
    if (open == std::string::npos) break;
    const std::size_t close = text.find('}', open);
    if (close == std::string::npos) n.fail("unterminated '${' in '" + text + "'");
    out += text.substr(pos, open - pos);
    try {
      out += num(detail::evaluate(text.substr(open + 2, close - open - 2), b));
    } catch (const std::invalid_argument& e) {
      n.fail("bad expression '" + text.substr(open, close - open + 1) + "': " + e.what() + bindings_note(b));
    }
    pos = close + 1;
  }
  return out + text.substr(pos);
}

struct RawManeuver {
  std::string name;  // as written (interpolated); "" = unnamed
  Node node;         // the maneuver map
  Bindings bindings;
};

struct RawTest {
  int number = 0;
  Node node;
  std::vector<RawManeuver> maneuvers;
};

struct RawSphere {
  int id = 0;
  Node node;
  std::vector<RawTest> tests;
};

}  // namespace

class TableLoader {
 public:
  TableLoader(const Node& root, Registry& registry, PluginLoader& plugins, PluginMode mode)
      : root_(root), registry_(registry), plugins_(plugins), mode_(mode) {}

  Plan run() {
    root_.expect_keys(config::table_keys());
    const Node format = root_.at("format");
    if (format.as_string() != "spheres/1") format.fail("unsupported format '" + format.as_string() + "' (expected spheres/1)");
    const Node name = root_.at("name");
    plan_.name_ = name.as_string();
    if (plan_.name_.empty()) name.fail("the table needs a name");
    plan_.source_ = root_.file();
    load_plugins();
    read_spheres();
    for (RawSphere& rs : raw_) build_sphere(rs);
    read_ground();
    instantiate_all();
    return std::move(plan_);
  }

 private:
  // --- plugins ------------------------------------------------------------------------------
  void load_plugins() {
    const auto list = root_.find("plugins");
    if (!list || list->is_null()) return;
    if (!list->is_sequence()) list->fail("expected a list of plugin library paths");
    // Only from the allowed directories (plugin_policy.hpp), checked before anything is opened.
    const PluginPolicy policy = PluginPolicy::for_table(root_.file());
    std::set<std::string> seen;
    for (const Node& item : list->elements()) {
      const std::string given = item.as_string();
      std::filesystem::path p(given);
      if (p.is_relative()) p = std::filesystem::path(root_.file()).parent_path() / p;
      const std::string path = p.lexically_normal().string();
      std::string resolved;
      try {
        resolved = check_plugin_path(path, policy);
        if (!seen.insert(resolved).second) item.fail("plugin '" + given + "' is listed twice");
        if (mode_ == PluginMode::Load) plugins_.load(resolved, registry_, item.location().str());
        else inspect_plugin_file(resolved);  // no code of the library runs
      } catch (const PluginError& e) {
        item.fail(e.what());
      }
      plan_.plugins_.push_back(resolved);
    }
    plugins_listed_ = !plan_.plugins_.empty();
  }

  // --- spheres, tests, repeat expansion -------------------------------------------------------
  void read_spheres() {
    const Node spheres = root_.at("spheres");
    if (!spheres.is_sequence() || spheres.size() < 1 || spheres.size() > static_cast<std::size_t>(kMaxSpheres))
      spheres.fail("expected a list of 1 to 3 spheres");
    std::vector<Node> masters;
    for (const Node& s : spheres.elements()) {
      if (!s.is_map()) s.fail("expected a sphere (a map with id, init, tests, ...)");
      s.expect_keys(config::table_sphere_keys());
      SpherePlan sp;
      const Node id = s.at("id");
      sp.id = id.as_int(1, kMaxSpheres);
      for (const SpherePlan& other : plan_.spheres_)
        if (other.id == sp.id) id.fail("sphere " + std::to_string(sp.id) + " is listed twice");
      if (auto m = s.find("pads_master")) {
        sp.pads_master = m->as_bool();
        if (sp.pads_master) masters.push_back(*m);
      }
      if (auto init = s.find("init")) sp.init = read_init(*init);
      plan_.spheres_.push_back(sp);
      RawSphere rs{sp.id, s, {}};
      const Node tests = s.at("tests");
      if (!tests.is_sequence() || tests.size() == 0) tests.fail("expected a list of tests (test: 1..200 with maneuvers)");
      for (const Node& t : tests.elements()) rs.tests.push_back(read_test(t, rs));
      raw_.push_back(std::move(rs));
    }
    if (masters.size() > 1)
      masters[1].fail("only one sphere can be the PADS master (sphere " + std::to_string(plan_.pads_master()) +
                      " already is; 4.3.10 rule 3)");
    if (masters.empty()) {
      if (plan_.spheres_.size() == 1) plan_.spheres_[0].pads_master = true;
      else spheres.fail("exactly one sphere must have pads_master: true (4.3.10 rule 3)");
    }
  }

  InitPlan read_init(const Node& n) {
    n.expect_keys({"position", "velocity", "quaternion", "rate", "control_frequency"});
    InitPlan init;
    if (auto p = n.find("position")) {
      init.position = p->as_vec3(config::Range::closed(-100.0, 100.0));
      init.position_location = p->location();
      init.position_key = p->path();
    }
    if (auto v = n.find("velocity")) init.velocity = v->as_vec3(config::Range::closed(-2.0, 2.0));
    if (auto q = n.find("quaternion")) init.attitude = read_quaternion(*q, {});
    if (auto w = n.find("rate")) init.rate = w->as_vec3(config::Range::closed(-3.0, 3.0));
    if (auto f = n.find("control_frequency")) init.control_frequency = f->as_int(kMinControlFrequency, kMaxControlFrequency);
    return init;
  }

  RawTest read_test(const Node& t, const RawSphere& rs) {
    if (!t.is_map()) t.fail("expected a test (a map with test and maneuvers)");
    t.expect_keys({"test", "maneuvers"});
    const Node number = t.at("test");
    RawTest rt{number.as_int(1, kMaxTests), t, {}};
    for (const RawTest& other : rs.tests)
      if (other.number == rt.number)
        number.fail("test " + std::to_string(rt.number) + " is defined twice for sphere " + std::to_string(rs.id));
    const Node list = t.at("maneuvers");
    expand(list, {}, rt.maneuvers, list);
    if (rt.maneuvers.empty()) list.fail("a test needs at least one maneuver");
    return rt;
  }

  void expand(const Node& list, const Bindings& b, std::vector<RawManeuver>& out, const Node& top) {
    if (!list.is_sequence()) list.fail("expected a list of maneuvers");
    for (const Node& item : list.elements()) {
      if (!item.is_map()) item.fail("expected a maneuver ({name, sequence}) or a repeat block ({repeat, maneuvers})");
      if (item.has("repeat")) {
        item.expect_keys({"repeat", "maneuvers"});
        const Node rep = item.at("repeat");
        if (!rep.is_map()) rep.fail("expected {for: NAME, values: [...]} or {for: NAME, count: N}");
        rep.expect_keys({"for", "values", "count"});
        const Node var = rep.at("for");
        const std::string name = var.as_string();
        std::string why;
        if (!detail::valid_variable(name, why)) var.fail(why);
        for (const auto& [outer, value] : b)
          if (outer == name) var.fail("variable '" + name + "' is already used by an enclosing repeat");
        std::vector<double> values;
        const auto vals = rep.find("values");
        const auto count = rep.find("count");
        if (vals && count) count->fail("give either values or count, not both");
        if (vals) {
          if (!vals->is_sequence() || vals->size() == 0) vals->fail("expected a non-empty list of values");
          for (const Node& v : vals->elements()) values.push_back(read_number(v, b, -1e300, 1e300, false));
        } else if (count) {
          const int n = read_integer(*count, b, 1, kMaxManeuvers);
          for (int k = 0; k < n; ++k) values.push_back(k);
        } else {
          rep.fail("missing required key 'values' (or 'count')");
        }
        const Node body = item.at("maneuvers");
        // An empty body is refused, so every pass through a repeat adds at least one maneuver and
        // the 200-maneuver cap below bounds the expansion work itself (nested repeats of empty
        // bodies once made 200^4 passes that added nothing).
        if (!body.is_sequence() || body.size() == 0) body.fail("expected a non-empty list of maneuvers to repeat");
        for (double v : values) {
          Bindings inner = b;
          inner.emplace_back(name, v);
          expand(body, inner, out, top);
        }
        continue;
      }
      item.expect_keys({"name", "sequence"});
      RawManeuver m{"", item, b};
      if (auto n = item.find("name")) m.name = interpolate(*n, n->as_string(), b);
      const Node seq = item.at("sequence");
      if (!seq.is_sequence() || seq.size() == 0) seq.fail("expected a non-empty list of modules");
      out.push_back(std::move(m));
      if (out.size() > static_cast<std::size_t>(kMaxManeuvers))
        top.fail("more than " + std::to_string(kMaxManeuvers) + " maneuvers in this test after repeat expansion (4.3.8 rule 4)");
    }
  }

  // --- sequences and parameters -----------------------------------------------------------------
  const RawSphere* raw_sphere(int id) const {
    for (const RawSphere& rs : raw_)
      if (rs.id == id) return &rs;
    return nullptr;
  }

  std::string sphere_list() const {
    std::vector<std::string> ids;
    for (const RawSphere& rs : raw_) ids.push_back(std::to_string(rs.id));
    return join(ids);
  }

  void build_sphere(RawSphere& rs) {
    SpherePlan& sp = *std::find_if(plan_.spheres_.begin(), plan_.spheres_.end(), [&](const SpherePlan& s) { return s.id == rs.id; });
    for (const RawTest& rt : rs.tests) {
      TestPlan tp;
      tp.number = rt.number;
      tp.location = rt.node.location();
      int number = 0;
      for (const RawManeuver& rm : rt.maneuvers) {
        ManeuverPlan mp;
        mp.number = ++number;
        mp.name = rm.name.empty() ? "maneuver " + std::to_string(mp.number) : rm.name;
        mp.location = rm.node.location();
        mp.bindings = rm.bindings;
        build_sequence(rs.id, rt, rm, mp);
        tp.maneuvers.push_back(std::move(mp));
      }
      sp.tests.push_back(std::move(tp));
    }
  }

  void build_sequence(int self, const RawTest& rt, const RawManeuver& rm, ManeuverPlan& mp) {
    const Node seq = rm.node.at("sequence");
    bool have_terminator = false, have_command = false, have_control = false;
    for (const Node& item : seq.elements()) {
      ModuleSpec spec = read_module(self, rt, rm, item);
      if (!spec.info) {
        // A plugin's module, plugins not loaded: it could be of any kind, so the rules that
        // depend on what came before are taken as met (validate says these are unchecked).
        have_terminator = have_command = have_control = true;
        ++plan_.unchecked_modules_;
        mp.modules.push_back(std::move(spec));
        continue;
      }
      const ModuleInfo& info = *spec.info;
      const unsigned w = info.effective_writes();
      auto rule = [&](const std::string& what) {
        throw ConfigError(spec.location, item.path() + "." + spec.name, what);
      };
      if (info.after_terminator && !have_terminator)
        rule(spec.name + " must come after a terminator in the sequence (4.3.6)");
      if (spec.params.has("when") && spec.params.text("when") == "terminate" && !have_terminator)
        rule("when: terminate needs a terminator before " + spec.name + " in the sequence");
      if (info.kind == ModuleKind::Controller && !have_command)
        rule(spec.name + " has no command before it to produce the state error (4.3.2: a maneuver begins with a command)");
      if (info.kind == ModuleKind::Mixer && !have_control)
        rule(spec.name + " has no controller before it to produce the control array (4.3.4)");
      have_terminator = have_terminator || info.can_terminate();
      have_command = have_command || (w & kWriteError);
      have_control = have_control || (w & kWriteControl);
      mp.modules.push_back(std::move(spec));
    }
    if (!have_terminator)
      seq.fail("maneuver " + std::to_string(mp.number) + " ('" + mp.name +
               "') has no terminator and would never end (4.3.5; a multi-type maneuver still needs one, 4.3.7)");
  }

  ModuleSpec read_module(int self, const RawTest& rt, const RawManeuver& rm, const Node& item) {
    std::string name;
    std::optional<Node> params;
    Location where = item.location();
    if (item.is_scalar()) {
      name = item.as_string();
    } else if (item.is_map()) {
      const auto entries = map_entries(item);
      if (entries.size() != 1) {
        std::vector<std::string> keys;
        for (const Entry& e : entries) keys.push_back(e.key);
        item.fail("each sequence entry names one module, found " + std::to_string(entries.size()) + " keys (" +
                  join(keys) + "): is a '-' missing?");
      }
      name = entries[0].key;
      params = entries[0].value;
      where = entries[0].key_location;
    } else {
      item.fail("expected a module: '- name: {parameters}'");
    }
    const std::string path = item.path() + "." + name;
    ModuleSpec spec;
    spec.name = name;
    spec.location = where;
    spec.info = registry_.find(name);
    if (!spec.info && mode_ == PluginMode::Inspect && plugins_listed_) return spec;  // maybe a plugin's
    if (!spec.info) throw ConfigError(where, path, "unknown module '" + name + "'" + hint(name, registry_.names()));
    spec.kind = spec.info->kind;
    spec.params = read_params(self, rt, rm, *spec.info, params, item, where, path);
    return spec;
  }

  ParamValues read_params(int self, const RawTest& rt, const RawManeuver& rm, const ModuleInfo& info,
                          const std::optional<Node>& params, const Node& item, const Location& where,
                          const std::string& path) {
    std::vector<Entry> given;
    if (params && !params->is_null()) {
      if (!params->is_map()) params->fail("expected the parameters of '" + info.name + "' as a map {name: value, ...}");
      given = map_entries(*params);
    }
    std::vector<std::string> names;
    for (const ParamDecl& d : info.params) names.push_back(d.name);
    for (const Entry& e : given)
      if (std::find(names.begin(), names.end(), e.key) == names.end())
        throw ConfigError(e.key_location, child_path(*params, e.key),
                          "unknown parameter '" + e.key + "' of " + info.name +
                              (names.empty() ? " (it takes none)" : hint(e.key, names) + " (parameters: " + join(names) + ")"));
    std::vector<ParamValue> values(info.params.size());
    // Maneuver references last: they may depend on a sphere parameter.
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t i = 0; i < info.params.size(); ++i) {
        const ParamDecl& d = info.params[i];
        if ((d.type == ParamType::Maneuver) != (pass == 1)) continue;
        ParamValue& v = values[i];
        v.name = d.name;
        v.type = d.type;
        const auto it = std::find_if(given.begin(), given.end(), [&](const Entry& e) { return e.key == d.name; });
        if (it == given.end()) {
          if (!d.has_default) {
            const std::string what = "missing parameter '" + d.name + "' of " + info.name + " (" + d.doc +
                                     (d.unit.empty() ? "" : ", " + d.unit) + ")";
            if (params && params->is_map()) params->fail(what);
            throw ConfigError(where, path, what);
          }
          v.numbers = d.default_numbers;
          v.text = d.default_text;
          v.defaulted = true;
          if (d.type == ParamType::Maneuver) v.numbers = {resolve_maneuver_text(d, v.text, values, info, self, rt, item)};
          continue;
        }
        read_value(d, it->value, rm.bindings, v, values, info, self, rt);
      }
    }
    return ParamValues(std::move(values));
  }

  Quaternion read_quaternion(const Node& n, const Bindings& b) {
    if (!n.is_sequence() || n.size() != 4)
      n.fail("expected a quaternion: a list of 4 numbers [q1, q2, q3, q4], scalar last");
    Vec4 q;
    for (int k = 0; k < 4; ++k) q[k] = read_number(n[static_cast<std::size_t>(k)], b, -1e300, 1e300, false);
    if (std::fabs(q.norm() - 1.0) > 1e-6) n.fail("quaternion must have unit length (|q| = " + num(q.norm()) + ")" + bindings_note(b));
    return Quaternion(q / q.norm());
  }

  int read_sphere_id(const Node& n, const Bindings& b, int self) {
    const int id = read_integer(n, b, 1, kMaxSpheres);
    if (!raw_sphere(id)) n.fail("sphere " + std::to_string(id) + " is not in this table (spheres: " + sphere_list() + ")");
    if (id == self) n.fail("sphere " + std::to_string(id) + " is this sphere; name another one");
    return id;
  }

  std::vector<Node> list_items(const Node& n) {
    if (n.is_sequence()) return n.elements();
    if (n.is_scalar()) return {n};
    n.fail("expected a list");
  }

  void read_value(const ParamDecl& d, const Node& n, const Bindings& b, ParamValue& v,
                  const std::vector<ParamValue>& values, const ModuleInfo& info, int self, const RawTest& rt) {
    switch (d.type) {
      case ParamType::Real:
        v.numbers = {read_number(n, b, d.min, d.max, d.min_open)};
        return;
      case ParamType::Integer:
        v.numbers = {static_cast<double>(read_integer(n, b, d.min, d.max))};
        return;
      case ParamType::Vector: {
        if (!n.is_sequence() || n.size() != static_cast<std::size_t>(d.size))
          n.fail("expected a list of " + std::to_string(d.size) + " numbers" +
                 (n.is_sequence() ? ", got " + std::to_string(n.size()) : ""));
        for (const Node& e : n.elements()) v.numbers.push_back(read_number(e, b, d.min, d.max, d.min_open));
        return;
      }
      case ParamType::Quaternion: {
        const Quaternion q = read_quaternion(n, b);
        v.numbers = {q.q1(), q.q2(), q.q3(), q.q4()};
        return;
      }
      case ParamType::IntegerList:
      case ParamType::SphereList: {
        const auto items = list_items(n);
        if (items.empty() || items.size() > static_cast<std::size_t>(d.size))
          n.fail("expected a list of 1 to " + std::to_string(d.size) + " numbers");
        for (const Node& e : items) {
          const int x = d.type == ParamType::SphereList ? read_sphere_id(e, b, self) : read_integer(e, b, d.min, d.max);
          if (std::find(v.numbers.begin(), v.numbers.end(), x) != v.numbers.end())
            e.fail(std::to_string(x) + " is listed twice");
          v.numbers.push_back(x);
        }
        return;
      }
      case ParamType::Choice: {
        const std::string s = n.as_string();
        if (std::find(d.choices.begin(), d.choices.end(), s) == d.choices.end())
          n.fail("'" + s + "' is not one of: " + join(d.choices) + hint(s, d.choices));
        v.text = s;
        return;
      }
      case ParamType::Sphere:
        v.numbers = {static_cast<double>(read_sphere_id(n, b, self))};
        return;
      case ParamType::Flags: {
        if (!n.is_sequence() || n.size() != static_cast<std::size_t>(d.size))
          n.fail("expected a list of " + std::to_string(d.size) + " true/false values");
        for (const Node& e : n.elements()) v.numbers.push_back(e.as_bool() ? 1.0 : 0.0);
        return;
      }
      case ParamType::Maneuver: {
        if (!n.is_scalar()) n.fail("expected a maneuver number, a maneuver name or next");
        const std::string s = n.yaml().Scalar();
        std::string text = s;
        if (is_expression(s)) text = num(read_integer(n, b, 1, kMaxManeuvers));
        v.text = s;
        v.numbers = {resolve_maneuver_text(d, text, values, info, self, rt, n)};
        return;
      }
    }
  }

  /// "next" → 0; a number → itself if the test has it; a name → its number (unique).
  double resolve_maneuver_text(const ParamDecl& d, const std::string& text, const std::vector<ParamValue>& values,
                               const ModuleInfo& info, int self, const RawTest& own_test, const Node& n) {
    if (text == "next") return kNextManeuver;
    int owner = self;
    if (!d.sphere_param.empty()) {
      for (std::size_t i = 0; i < info.params.size(); ++i)
        if (info.params[i].name == d.sphere_param && !values[i].numbers.empty()) owner = static_cast<int>(values[i].numbers[0]);
    }
    const RawSphere* rs = raw_sphere(owner);
    const RawTest* rt = nullptr;
    if (owner == self) rt = &own_test;
    else if (rs)
      for (const RawTest& t : rs->tests)
        if (t.number == own_test.number) rt = &t;
    const std::string where = "test " + std::to_string(own_test.number) + " of sphere " + std::to_string(owner);
    if (!rt) n.fail("sphere " + std::to_string(owner) + " has no test " + std::to_string(own_test.number));
    const int count = static_cast<int>(rt->maneuvers.size());
    char* end = nullptr;
    const long k = std::strtol(text.c_str(), &end, 10);
    if (!text.empty() && end && *end == '\0') {
      if (k < 1 || k > count)
        n.fail("maneuver " + text + " does not exist: " + where + " has " + std::to_string(count) + " maneuvers");
      return static_cast<double>(k);
    }
    std::vector<int> hits;
    std::vector<std::string> names;
    for (int i = 0; i < count; ++i) {
      const std::string& nm = rt->maneuvers[static_cast<std::size_t>(i)].name;
      if (nm.empty()) continue;
      names.push_back(nm);
      if (nm == text) hits.push_back(i + 1);
    }
    if (hits.empty())
      n.fail("no maneuver named '" + text + "' in " + where + hint(text, names) + " (a maneuver is a number, a name or next)");
    if (hits.size() > 1) {
      std::vector<std::string> ks;
      for (int h : hits) ks.push_back(std::to_string(h));
      n.fail("maneuver name '" + text + "' is ambiguous in " + where + ": maneuvers " + join(ks) + " have it");
    }
    return hits[0];
  }

  // --- ground commands ---------------------------------------------------------------------------
  void read_ground() {
    const auto list = root_.find("ground");
    plan_.ground_location_ = list ? list->location() : root_.location();
    if (!list || list->is_null()) return;
    if (!list->is_sequence()) list->fail("expected a list of ground commands {at, cmd[, test]}");
    double last = 0.0;
    for (const Node& c : list->elements()) {
      if (!c.is_map()) c.fail("expected a ground command {at, cmd[, test]}");
      c.expect_keys({"at", "cmd", "test"});
      GroundCommand g;
      g.location = c.location();
      const Node at = c.at("at");
      g.at = at.as_double(config::Range::non_negative());
      if (g.at < last) at.fail("ground commands must be in time order (the previous one is at " + num(last) + " s)");
      last = g.at;
      const std::string cmd = c.at("cmd").as_enum({"power_on", "enable", "begin_test", "abort", "power_off"});
      g.cmd = cmd == "power_on" ? GroundCommandType::PowerOn
              : cmd == "enable" ? GroundCommandType::Enable
              : cmd == "begin_test" ? GroundCommandType::BeginTest
              : cmd == "abort" ? GroundCommandType::Abort
                               : GroundCommandType::PowerOff;
      if (g.cmd == GroundCommandType::BeginTest) {
        const Node t = c.at("test");
        g.test = t.as_int(1, kMaxTests);
        for (const SpherePlan& s : plan_.spheres_)
          if (!s.test(g.test)) t.fail("sphere " + std::to_string(s.id) + " has no test " + std::to_string(g.test));
      } else if (auto t = c.find("test")) {
        t->fail("'test' applies only to begin_test");
      }
      plan_.ground_.push_back(g);
    }
  }

  // --- every module is built once before anything flies ------------------------------------------
  void instantiate_all() {
    for (const SpherePlan& s : plan_.spheres_)
      for (const TestPlan& t : s.tests)
        for (const ManeuverPlan& m : t.maneuvers)
          for (const ModuleSpec& spec : m.modules) {
            if (!spec.info) continue;  // not loaded (PluginMode::Inspect)
            const std::string from = spec.info->library ? " of plugin '" + spec.info->origin + "'" : "";
            // For the crash handler: which factory runs (and the destructor of what it made).
            const std::string site = "factory of module '" + spec.name + "'" + from + " at " + spec.location.str();
            try {
              PluginCallScope running(spec.info->library ? site.c_str() : nullptr);
              instantiate(spec.info, spec.params);
            } catch (...) {
              throw ConfigError(spec.location, "", "module '" + spec.name + "'" + from + ": " + current_exception_text());
            }
          }
  }

  const Node root_;
  Registry& registry_;
  PluginLoader& plugins_;
  const PluginMode mode_;
  bool plugins_listed_ = false;
  Plan plan_;
  std::vector<RawSphere> raw_;
};

Plan parse_table(const config::Node& root, Registry& registry, PluginLoader& plugins, PluginMode mode) {
  return TableLoader(root, registry, plugins, mode).run();
}

Plan load_table(const std::string& path, Registry& registry, PluginLoader& plugins, PluginMode mode) {
  return parse_table(config::Node::load_file(path), registry, plugins, mode);
}

// --- building parameters in code ------------------------------------------------------------------

std::string check_param(const ParamDecl& d, const std::vector<double>& x) {
  auto in_range = [&](double v) { return (d.min_open ? v > d.min : v >= d.min) && v <= d.max && std::isfinite(v); };
  switch (d.type) {
    case ParamType::Real:
    case ParamType::Integer:
    case ParamType::Sphere:
    case ParamType::Maneuver:
      if (x.size() != 1) return "expected one value";
      if (d.type == ParamType::Maneuver) return x[0] >= 0 && x[0] <= kMaxManeuvers ? "" : "maneuver out of range";
      if (!in_range(x[0])) return "value " + num(x[0]) + " is out of range";
      if (d.type != ParamType::Real && std::fabs(x[0] - std::round(x[0])) > 1e-9) return "expected an integer";
      return "";
    case ParamType::Vector:
    case ParamType::Flags:
      if (x.size() != static_cast<std::size_t>(d.size)) return "expected " + std::to_string(d.size) + " values";
      if (d.type == ParamType::Vector)
        for (double v : x)
          if (!in_range(v)) return "value " + num(v) + " is out of range";
      return "";
    case ParamType::Quaternion: {
      if (x.size() != 4) return "expected 4 values";
      const double n = std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
      return std::fabs(n - 1.0) <= 1e-6 ? "" : "quaternion must have unit length";
    }
    case ParamType::IntegerList:
    case ParamType::SphereList:
      if (x.empty() || x.size() > static_cast<std::size_t>(d.size)) return "wrong number of values";
      for (double v : x)
        if (!in_range(v)) return "value " + num(v) + " is out of range";
      return "";
    case ParamType::Choice: return "";
  }
  return "";
}

ParamValues make_params(const ModuleInfo& info, const std::vector<std::pair<std::string, std::vector<double>>>& given) {
  for (const auto& entry : given) {
    const std::string& name = entry.first;  // not a structured binding: C++17 lambdas cannot capture one
    if (std::none_of(info.params.begin(), info.params.end(), [&](const ParamDecl& d) { return d.name == name; }))
      throw std::invalid_argument(info.name + ": unknown parameter '" + name + "'");
  }
  std::vector<ParamValue> values;
  for (const ParamDecl& d : info.params) {
    ParamValue v;
    v.name = d.name;
    v.type = d.type;
    const auto it = std::find_if(given.begin(), given.end(), [&](const auto& g) { return g.first == d.name; });
    if (it != given.end()) {
      v.numbers = it->second;
    } else if (d.has_default) {
      v.numbers = d.default_numbers;
      v.text = d.default_text;
      v.defaulted = true;
    } else {
      throw std::invalid_argument(info.name + ": missing parameter '" + d.name + "'");
    }
    if (d.type == ParamType::Choice) {
      if (std::find(d.choices.begin(), d.choices.end(), v.text) == d.choices.end())
        throw std::invalid_argument(info.name + ": parameter '" + d.name + "' needs one of its choices");
    } else if (const std::string why = check_param(d, v.numbers); !why.empty()) {
      throw std::invalid_argument(info.name + ": parameter '" + d.name + "': " + why);
    }
    if (d.type == ParamType::Maneuver && v.text.empty())
      v.text = v.numbers[0] == 0 ? "next" : std::to_string(static_cast<int>(v.numbers[0]));
    values.push_back(std::move(v));
  }
  return ParamValues(std::move(values));
}

// --- printing -------------------------------------------------------------------------------------

std::string format_param(const ParamValue& v, const ParamDecl* d) {
  const std::string unit = d && !d->unit.empty() ? " " + d->unit : "";
  auto list = [&](bool as_bool) {
    std::vector<std::string> parts;
    for (double x : v.numbers) parts.push_back(as_bool ? (x != 0.0 ? "true" : "false") : num(x));
    return "[" + join(parts) + "]";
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
    default: return (v.numbers.empty() ? std::string("?") : num(v.numbers[0])) + unit;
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
    o << "\n  " << num(g.at) << " s  " << ground_command_name(g.cmd);
    if (g.cmd == GroundCommandType::BeginTest) o << " " << g.test;
  }
  o << "\n";
  for (const SpherePlan& s : plan.spheres()) {
    o << "sphere " << s.id << (s.pads_master ? " (PADS master)" : "") << ": control frequency "
      << s.init.control_frequency << " Hz";
    if (s.init.position) o << ", initial position [" << num(s.init.position->x()) << ", " << num(s.init.position->y())
                           << ", " << num(s.init.position->z()) << "] m";
    o << "\n";
    for (const TestPlan& t : s.tests) {
      o << "  test " << t.number << ": " << t.maneuvers.size() << " maneuver" << (t.maneuvers.size() == 1 ? "" : "s") << "\n";
      for (const ManeuverPlan& m : t.maneuvers) {
        o << "    maneuver " << m.number << " '" << m.name << "'" << bindings_note(m.bindings) << "  ["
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
