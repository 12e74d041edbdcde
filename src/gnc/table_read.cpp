// Reading a maneuver table's YAML (table_loader.hpp): the value readers every part uses (numbers
// and "${...}" expressions of repeat variables, interpolated names, maps with located keys), the
// spheres and their tests with `repeat` expanded into a flat maneuver list (4.3.8), and the
// ground script.
#include <algorithm>
#include <cmath>
#include <utility>

#include "spheres/config/table_keys.hpp"
#include "table_loader.hpp"

namespace spheres::sci::table {

using config::ConfigError;

std::string join(const std::vector<std::string>& v, const std::string& sep) {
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
  for (const auto& [k, v] : b) parts.push_back(k + " = " + config::format_number(v));
  return " (with " + join(parts) + ")";
}

namespace {
Location mark_location(const Node& parent, const YAML::Mark& m) {
  Location loc{parent.file(), 0, 0};
  if (m.line >= 0) {
    loc.line = m.line + 1;
    loc.column = m.column + 1;
  }
  return loc;
}
}  // namespace

std::string child_path(const Node& parent, const std::string& key) {
  return parent.path().empty() ? key : parent.path() + "." + key;
}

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
      if (!range.contains(x)) n.fail("value " + config::format_number(x) + " of '" + s + "' is out of range " + range.str() + bindings_note(b));
      return x;
    }
    if (s.find("${") != std::string::npos) n.fail("an expression must be the whole value, as \"${...}\", got '" + s + "'");
  }
  return n.as_double(range);
}

int read_integer(const Node& n, const Bindings& b, double lo, double hi) {
  const double x = read_number(n, b, -1e300, 1e300, false);
  if (std::fabs(x - std::round(x)) > 1e-9) n.fail("expected an integer, got " + config::format_number(x));
  if (x < lo || x > hi) n.fail("value " + config::format_number(x) + " is out of range [" + config::format_number(lo) + ", " + config::format_number(hi) + "]");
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
      out += config::format_number(detail::evaluate(text.substr(open + 2, close - open - 2), b));
    } catch (const std::invalid_argument& e) {
      n.fail("bad expression '" + text.substr(open, close - open + 1) + "': " + e.what() + bindings_note(b));
    }
    pos = close + 1;
  }
  return out + text.substr(pos);
}

Quaternion read_quaternion(const Node& n, const Bindings& b) {
  if (!n.is_sequence() || n.size() != 4)
    n.fail("expected a quaternion: a list of 4 numbers [q1, q2, q3, q4], scalar last");
  Vec4 q;
  for (int k = 0; k < 4; ++k) q[k] = read_number(n[static_cast<std::size_t>(k)], b, -1e300, 1e300, false);
  if (std::fabs(q.norm() - 1.0) > 1e-6) n.fail("quaternion must have unit length (|q| = " + config::format_number(q.norm()) + ")" + bindings_note(b));
  return Quaternion(q / q.norm());
}

void TableLoader::read_spheres() {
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

InitPlan TableLoader::read_init(const Node& n) {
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

RawTest TableLoader::read_test(const Node& t, const RawSphere& rs) {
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

void TableLoader::expand(const Node& list, const Bindings& b, std::vector<RawManeuver>& out, const Node& top) {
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

void TableLoader::read_ground() {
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
    if (g.at < last) at.fail("ground commands must be in time order (the previous one is at " + config::format_number(last) + " s)");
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

}  // namespace spheres::sci::table
