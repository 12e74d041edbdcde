// Each parameter type's rules in one function (table_loader.hpp): what shape a value has, the
// range of its numbers, what it may name. The table's YAML and make_params (modules built in
// code: tests, the SCI's housekeeping maneuvers) are two ParamSources of the same functions, so a
// value a table refuses is refused in code too, with the same words.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "table_loader.hpp"

namespace spheres::sci {
namespace table {
namespace {

void read_real(const ParamDecl& d, ParamSource& s, ParamValue& v) {
  v.numbers = {s.number(ParamSource::kWhole, d.min, d.max, d.min_open)};
}

void read_integer_param(const ParamDecl& d, ParamSource& s, ParamValue& v) {
  v.numbers = {static_cast<double>(s.integer(ParamSource::kWhole, d.min, d.max))};
}

void read_vector(const ParamDecl& d, ParamSource& s, ParamValue& v) {
  const auto n = static_cast<std::size_t>(d.size);
  s.list(n, n, "numbers", false);
  for (std::size_t i = 0; i < n; ++i) v.numbers.push_back(s.number(i, d.min, d.max, d.min_open));
}

// [q1, q2, q3, q4], scalar last (docs/DESIGN.md's convention, Table B.1), of unit length.
void read_quaternion_param(const ParamDecl&, ParamSource& s, ParamValue& v) {
  s.list(4, 4, "numbers [q1, q2, q3, q4], scalar last", false);
  Vec4 q;
  for (std::size_t i = 0; i < 4; ++i) q[static_cast<int>(i)] = s.number(i, -1e300, 1e300, false);
  if (std::fabs(q.norm() - 1.0) > 1e-6)
    s.fail(ParamSource::kWhole, "quaternion must have unit length (|q| = " + config::format_number(q.norm()) + ")" + s.note());
  q /= q.norm();
  v.numbers = {q[0], q[1], q[2], q[3]};
}

// Thruster lists, sphere lists: 1..size distinct entries; a single value is a list of one.
void read_id_list(const ParamDecl& d, ParamSource& s, ParamValue& v) {
  const std::size_t n = s.list(1, static_cast<std::size_t>(d.size), "numbers", true);
  for (std::size_t i = 0; i < n; ++i) {
    const int x = d.type == ParamType::SphereList ? s.sphere(i) : s.integer(i, d.min, d.max);
    if (std::find(v.numbers.begin(), v.numbers.end(), x) != v.numbers.end()) s.fail(i, std::to_string(x) + " is listed twice");
    v.numbers.push_back(x);
  }
}

void read_choice(const ParamDecl& d, ParamSource& s, ParamValue& v) {
  const std::string t = s.text();
  if (std::find(d.choices.begin(), d.choices.end(), t) == d.choices.end())
    s.fail(ParamSource::kWhole, "'" + t + "' is not one of: " + join(d.choices) + hint(t, d.choices));
  v.text = t;
}

void read_sphere(const ParamDecl&, ParamSource& s, ParamValue& v) {
  v.numbers = {static_cast<double>(s.sphere(ParamSource::kWhole))};
}

void read_flags(const ParamDecl& d, ParamSource& s, ParamValue& v) {
  const auto n = static_cast<std::size_t>(d.size);
  s.list(n, n, "true/false values", false);
  for (std::size_t i = 0; i < n; ++i) v.numbers.push_back(s.flag(i) ? 1.0 : 0.0);
}

void read_maneuver(const ParamDecl& d, ParamSource& s, ParamValue& v) { s.maneuver(d, v); }

using ReadFn = void (*)(const ParamDecl&, ParamSource&, ParamValue&);
struct TypeRule {
  ParamType type;
  ReadFn read;
};
// In ParamType's order (checked in read_param).
constexpr TypeRule kRules[] = {
    {ParamType::Real, read_real},
    {ParamType::Integer, read_integer_param},
    {ParamType::Vector, read_vector},
    {ParamType::Quaternion, read_quaternion_param},
    {ParamType::IntegerList, read_id_list},
    {ParamType::Choice, read_choice},
    {ParamType::Maneuver, read_maneuver},
    {ParamType::Sphere, read_sphere},
    {ParamType::SphereList, read_id_list},
    {ParamType::Flags, read_flags},
};

/// Numbers given in code (make_params): problems throw std::invalid_argument naming the module
/// and parameter.
class CodeSource final : public ParamSource {
 public:
  CodeSource(const ModuleInfo& info, const ParamDecl& d, const std::vector<double>& x, const std::string& text)
      : info_(info), d_(d), x_(x), text_(text) {}
  std::size_t list(std::size_t lo, std::size_t hi, const std::string& what, bool) override {
    if (x_.size() < lo || x_.size() > hi)
      fail(kWhole, "expected a list of " + (lo == hi ? std::to_string(lo) : std::to_string(lo) + " to " + std::to_string(hi)) +
                       " " + what + ", got " + std::to_string(x_.size()));
    return x_.size();
  }
  double number(std::size_t i, double lo, double hi, bool lo_open) override {
    const double x = at(i);
    const config::Range range{lo, hi, !lo_open, true};
    if (!std::isfinite(x) || !range.contains(x))
      fail(i, "value " + config::format_number(x) + " is out of range " + range.str());
    return x;
  }
  int integer(std::size_t i, double lo, double hi) override {
    const double x = at(i);
    if (!std::isfinite(x) || std::fabs(x - std::round(x)) > 1e-9) fail(i, "expected an integer, got " + config::format_number(x));
    if (x < lo || x > hi)
      fail(i, "value " + config::format_number(x) + " is out of range [" + config::format_number(lo) + ", " +
                  config::format_number(hi) + "]");
    return static_cast<int>(std::lround(x));
  }
  bool flag(std::size_t i) override { return at(i) != 0.0; }
  std::string text() override { return text_; }
  int sphere(std::size_t i) override { return integer(i, 1, kMaxSpheres); }
  void maneuver(const ParamDecl&, ParamValue& v) override {
    const int k = integer(kWhole, 0, kMaxManeuvers);  // 0: next; which exist is the table's to know
    v.numbers = {static_cast<double>(k)};
    v.text = text_.empty() ? (k == kNextManeuver ? "next" : std::to_string(k)) : text_;
  }
  [[noreturn]] void fail(std::size_t i, const std::string& why) override {
    const std::string element = i == kWhole || x_.size() <= 1 ? "" : " [" + std::to_string(i) + "]";
    throw std::invalid_argument(info_.name + ": parameter '" + d_.name + "'" + element + ": " + why);
  }

 private:
  double at(std::size_t i) {
    if (i == kWhole) {
      if (x_.size() != 1) fail(kWhole, "expected one value, got " + std::to_string(x_.size()));
      return x_[0];
    }
    return x_.at(i);
  }
  const ModuleInfo& info_;
  const ParamDecl& d_;
  const std::vector<double>& x_;
  const std::string& text_;
};

}  // namespace

void read_param(const ParamDecl& d, ParamSource& source, ParamValue& v) {
  const auto k = static_cast<std::size_t>(d.type);
  static_assert(sizeof kRules / sizeof kRules[0] == static_cast<std::size_t>(ParamType::Flags) + 1);
  if (k >= sizeof kRules / sizeof kRules[0] || kRules[k].type != d.type) throw std::logic_error("parameter type table out of order");
  kRules[k].read(d, source, v);
}

}  // namespace table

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
    std::vector<double> numbers;
    std::string text;
    const auto it = std::find_if(given.begin(), given.end(), [&](const auto& g) { return g.first == d.name; });
    if (it != given.end()) {
      numbers = it->second;
    } else if (d.has_default) {
      numbers = d.default_numbers;
      text = d.default_text;
      v.defaulted = true;
    } else {
      throw std::invalid_argument(info.name + ": missing parameter '" + d.name + "'");
    }
    table::CodeSource source(info, d, numbers, text);
    table::read_param(d, source, v);
    values.push_back(std::move(v));
  }
  return ParamValues(std::move(values));
}

}  // namespace spheres::sci
