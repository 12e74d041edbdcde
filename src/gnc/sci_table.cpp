// Maneuver tables → Plan (table_loader.hpp has the loader's parts; docs/DESIGN.md §4 "Maneuver table
// format"): plugins, each maneuver's module sequence and the order rules between its modules
// (4.3.2, 4.3.4 to 4.3.7), the parameters of each module, and building every module once before
// anything flies.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "spheres/config/table_keys.hpp"
#include "spheres/sci/plugin_boundary.hpp"
#include "spheres/sci/plugin_policy.hpp"
#include "table_loader.hpp"

namespace spheres::sci {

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

namespace table {

using config::ConfigError;

namespace {

/// A parameter's value in the table: located errors, expressions of the repeat variables, sphere
/// and maneuver references resolved against the table.
class YamlSource final : public ParamSource {
 public:
  YamlSource(const TableLoader& loader, const Node& n, const Bindings& b, int self, const RawTest& test,
             const ModuleInfo& info, const std::vector<ParamValue>& values)
      : loader_(loader), n_(n), b_(b), self_(self), test_(test), info_(info), values_(values) {}
  std::size_t list(std::size_t lo, std::size_t hi, const std::string& what, bool scalar_ok) override {
    const std::string expected =
        "expected a list of " + (lo == hi ? std::to_string(lo) : std::to_string(lo) + " to " + std::to_string(hi)) + " " + what;
    if (n_.is_sequence()) items_ = n_.elements();
    else if (scalar_ok && n_.is_scalar()) items_ = {n_};
    else n_.fail(expected);
    if (items_.size() < lo || items_.size() > hi) n_.fail(expected + ", got " + std::to_string(items_.size()));
    return items_.size();
  }
  double number(std::size_t i, double lo, double hi, bool lo_open) override { return read_number(at(i), b_, lo, hi, lo_open); }
  int integer(std::size_t i, double lo, double hi) override { return read_integer(at(i), b_, lo, hi); }
  bool flag(std::size_t i) override { return at(i).as_bool(); }
  std::string text() override { return n_.as_string(); }
  int sphere(std::size_t i) override { return loader_.read_sphere_id(at(i), b_, self_); }
  void maneuver(const ParamDecl& d, ParamValue& v) override {
    if (!n_.is_scalar()) n_.fail("expected a maneuver number, a maneuver name or next");
    const std::string s = n_.yaml().Scalar();
    std::string text = s;
    if (is_expression(s)) text = config::format_number(read_integer(n_, b_, 1, kMaxManeuvers));
    v.text = s;
    v.numbers = {loader_.resolve_maneuver_text(d, text, values_, info_, self_, test_, n_)};
  }
  [[noreturn]] void fail(std::size_t i, const std::string& why) override { at(i).fail(why); }
  std::string note() const override { return bindings_note(b_); }

 private:
  const Node& at(std::size_t i) const { return i == kWhole ? n_ : items_.at(i); }
  const TableLoader& loader_;
  const Node& n_;
  const Bindings& b_;
  int self_;
  const RawTest& test_;
  const ModuleInfo& info_;
  const std::vector<ParamValue>& values_;
  std::vector<Node> items_;
};

}  // namespace

Plan TableLoader::run() {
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

void TableLoader::load_plugins() {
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

void TableLoader::build_sphere(RawSphere& rs) {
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

void TableLoader::build_sequence(int self, const RawTest& rt, const RawManeuver& rm, ManeuverPlan& mp) {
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

ModuleSpec TableLoader::read_module(int self, const RawTest& rt, const RawManeuver& rm, const Node& item) {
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

ParamValues TableLoader::read_params(int self, const RawTest& rt, const RawManeuver& rm, const ModuleInfo& info,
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
      YamlSource source(*this, it->value, rm.bindings, self, rt, info, values);
      read_param(d, source, v);
    }
  }
  return ParamValues(std::move(values));
}

void TableLoader::instantiate_all() {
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

}  // namespace table

Plan parse_table(const config::Node& root, Registry& registry, PluginLoader& plugins, PluginMode mode) {
  return table::TableLoader(root, registry, plugins, mode).run();
}

Plan load_table(const std::string& path, Registry& registry, PluginLoader& plugins, PluginMode mode) {
  return parse_table(config::Node::load_file(path), registry, plugins, mode);
}

}  // namespace spheres::sci
