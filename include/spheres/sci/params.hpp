// Typed module parameters (docs/DESIGN.md §4): each module type declares its parameters with a name,
// a unit, a range, an optional default and a one-line doc; the table loader checks every value
// against the declaration before anything flies and hands the module a ParamValues.
//
// Header-only on purpose: plugins use these types without linking any spheres symbol.
#pragma once

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "spheres/math/quaternion.hpp"
#include "spheres/math/types.hpp"

namespace spheres::sci {

enum class ParamType {
  Real,         ///< one number (min/max)
  Integer,      ///< one whole number (min/max)
  Vector,       ///< exactly `size` numbers (each in min/max), e.g. position[3]
  Quaternion,   ///< four numbers of unit length (within 1e-6), scalar last; stored normalised
  IntegerList,  ///< 1..`size` distinct whole numbers in min/max, e.g. thrusters[k]
  Choice,       ///< one word of `choices`
  Maneuver,     ///< a maneuver number, a maneuver name or `next` (resolved to a number, 0 = next)
  Sphere,       ///< a sphere id of the table, not this sphere
  SphereList,   ///< 1..3 distinct sphere ids of the table, not this sphere
  Flags,        ///< exactly `size` booleans, e.g. enable_pos[3]
};

const char* param_type_name(ParamType t);

/// Declaration of one parameter.
struct ParamDecl {
  std::string name;
  ParamType type = ParamType::Real;
  std::string unit;  ///< SI unit ("m", "N/m", "s", "rad", "ms", "" for none)
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;  ///< min excluded
  int size = 1;           ///< Vector/Flags: exact length; IntegerList: maximum length
  std::vector<std::string> choices;  ///< Choice
  /// Maneuver: the Sphere parameter naming whose maneuvers the value refers to ("" = own).
  std::string sphere_param;
  bool has_default = false;
  std::vector<double> default_numbers;  ///< numeric default (Flags: 0/1)
  std::string default_text;             ///< Choice / Maneuver default
  std::string doc;                      ///< one line

  // --- builders -------------------------------------------------------------------------------
  static ParamDecl real(std::string name, std::string unit, double lo, double hi, std::string doc,
                        bool lo_open = false) {
    ParamDecl d = base(std::move(name), ParamType::Real, std::move(unit), std::move(doc));
    d.min = lo;
    d.max = hi;
    d.min_open = lo_open;
    return d;
  }
  static ParamDecl integer(std::string name, std::string unit, int lo, int hi, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::Integer, std::move(unit), std::move(doc));
    d.min = lo;
    d.max = hi;
    return d;
  }
  static ParamDecl vector(std::string name, int n, std::string unit, double lo, double hi, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::Vector, std::move(unit), std::move(doc));
    d.size = n;
    d.min = lo;
    d.max = hi;
    return d;
  }
  static ParamDecl quaternion(std::string name, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::Quaternion, "", std::move(doc));
    d.size = 4;
    return d;
  }
  static ParamDecl integer_list(std::string name, int max_count, int lo, int hi, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::IntegerList, "", std::move(doc));
    d.size = max_count;
    d.min = lo;
    d.max = hi;
    return d;
  }
  static ParamDecl choice(std::string name, std::vector<std::string> options, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::Choice, "", std::move(doc));
    d.choices = std::move(options);
    return d;
  }
  static ParamDecl maneuver(std::string name, std::string sphere_param, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::Maneuver, "", std::move(doc));
    d.sphere_param = std::move(sphere_param);
    return d;
  }
  static ParamDecl sphere(std::string name, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::Sphere, "", std::move(doc));
    d.min = 1;
    d.max = 3;
    return d;
  }
  static ParamDecl sphere_list(std::string name, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::SphereList, "", std::move(doc));
    d.size = 3;
    d.min = 1;
    d.max = 3;
    return d;
  }
  static ParamDecl flags(std::string name, int n, std::string doc) {
    ParamDecl d = base(std::move(name), ParamType::Flags, "", std::move(doc));
    d.size = n;
    return d;
  }
  ParamDecl with_default(double x) && {
    has_default = true;
    default_numbers = {x};
    return std::move(*this);
  }
  ParamDecl with_default_vector(std::vector<double> xs) && {
    has_default = true;
    default_numbers = std::move(xs);
    return std::move(*this);
  }
  ParamDecl with_default_text(std::string text) && {
    has_default = true;
    default_text = std::move(text);
    return std::move(*this);
  }

 private:
  static ParamDecl base(std::string name, ParamType t, std::string unit, std::string doc) {
    ParamDecl d;
    d.name = std::move(name);
    d.type = t;
    d.unit = std::move(unit);
    d.doc = std::move(doc);
    return d;
  }
};

/// A resolved, checked parameter value.
struct ParamValue {
  std::string name;
  ParamType type = ParamType::Real;
  std::vector<double> numbers;  ///< every numeric type (Maneuver: the resolved number, 0 = next)
  std::string text;             ///< Choice; Maneuver: as written ("next", a name or a number)
  bool defaulted = false;       ///< taken from the declaration's default
};

/// The checked parameters of one module instance, in declaration order.
class ParamValues {
 public:
  ParamValues() = default;
  explicit ParamValues(std::vector<ParamValue> values) : values_(std::move(values)) {}

  const std::vector<ParamValue>& values() const { return values_; }
  bool has(const std::string& name) const { return find(name) != nullptr; }

  const ParamValue& get(const std::string& name) const {
    if (const ParamValue* v = find(name)) return *v;
    throw std::invalid_argument("no parameter '" + name + "'");
  }
  double real(const std::string& name) const { return get(name).numbers.at(0); }
  int integer(const std::string& name) const { return static_cast<int>(std::lround(get(name).numbers.at(0))); }
  Vec3 vec3(const std::string& name) const {
    const auto& n = get(name).numbers;
    if (n.size() != 3) throw std::invalid_argument("parameter '" + name + "' is not a 3-vector");
    return {n[0], n[1], n[2]};
  }
  spheres::Quaternion quaternion(const std::string& name) const {
    const auto& n = get(name).numbers;
    if (n.size() != 4) throw std::invalid_argument("parameter '" + name + "' is not a quaternion");
    return {n[0], n[1], n[2], n[3]};
  }
  std::vector<int> integers(const std::string& name) const {
    std::vector<int> out;
    for (double x : get(name).numbers) out.push_back(static_cast<int>(std::lround(x)));
    return out;
  }
  std::vector<bool> flags(const std::string& name) const {
    std::vector<bool> out;
    for (double x : get(name).numbers) out.push_back(x != 0.0);
    return out;
  }
  const std::string& text(const std::string& name) const { return get(name).text; }
  /// Maneuver parameters: the resolved maneuver number, kNextManeuver (0) for `next`.
  int maneuver(const std::string& name) const { return integer(name); }

 private:
  const ParamValue* find(const std::string& name) const {
    for (const ParamValue& v : values_)
      if (v.name == name) return &v;
    return nullptr;
  }
  std::vector<ParamValue> values_;
};

}  // namespace spheres::sci
