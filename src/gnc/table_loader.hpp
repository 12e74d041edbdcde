// The maneuver table loader's parts (private to spheres_gnc). A table is read in four steps, each
// in its own file:
//   table_read.cpp      the YAML: spheres, tests, `repeat` expansion, the ground script
//   param_types.cpp     each parameter type's rules, one function per type, for the table and for
//                       parameters built in code (make_params)
//   table_refs.cpp      maneuver and sphere references (numbers, names, next; other spheres' tests)
//   sci_table.cpp       plugins, module sequences and their order rules, building every module
// and table_describe.cpp prints a Plan. The rules are the reference's (M. O. Hilstad, MIT S.M.
// thesis, 2002): the maneuver list rules of 4.3.8 and the init_gsp rules of 4.3.10.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sci_expression.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/plugin.hpp"

namespace spheres::sci::table {

using config::Location;
using config::Node;
using detail::Bindings;

// --- reading YAML (table_read.cpp) -----------------------------------------------------------------

std::string join(const std::vector<std::string>& v, const std::string& sep = ", ");
std::string hint(const std::string& name, const std::vector<std::string>& known);  ///< " (did you mean …?)"
std::string bindings_note(const Bindings& b);  ///< " (with i = 2, …)", or "" without bindings
std::string child_path(const Node& parent, const std::string& key);

/// Key → (value node, location of the key) of a map, in file order, rejecting repeated keys.
struct Entry {
  std::string key;
  Node value;
  Location key_location;
};
std::vector<Entry> map_entries(const Node& map);

bool is_expression(const std::string& s);  ///< the whole value is "${...}"
/// A number, or a "${...}" expression of the bindings, checked against [lo, hi] (lo open if asked).
double read_number(const Node& n, const Bindings& b, double lo, double hi, bool lo_open);
int read_integer(const Node& n, const Bindings& b, double lo, double hi);
/// Text with every "${...}" replaced by its value.
std::string interpolate(const Node& n, const std::string& text, const Bindings& b);
/// [q1, q2, q3, q4], scalar last, of unit length (normalised).
Quaternion read_quaternion(const Node& n, const Bindings& b);

/// A maneuver as read, before its sequence is built: repeat blocks expanded, bindings kept.
struct RawManeuver {
  std::string name;  ///< as written (interpolated); "" = unnamed
  Node node;         ///< the maneuver map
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

// --- parameter types (param_types.cpp) ---------------------------------------------------------

/// Where a parameter's value comes from: a table's YAML or numbers given in code. Each type's
/// function asks it for the value's shape and elements; the source reports problems its way (a
/// located ConfigError, or std::invalid_argument naming module and parameter).
class ParamSource {
 public:
  static constexpr std::size_t kWhole = SIZE_MAX;  ///< "the value itself", for scalars
  virtual ~ParamSource() = default;
  /// The value as a list of lo..hi elements, each `what` ("numbers", "true/false values");
  /// `scalar_ok`: a single value counts as a list of one. Returns the element count.
  virtual std::size_t list(std::size_t lo, std::size_t hi, const std::string& what, bool scalar_ok) = 0;
  virtual double number(std::size_t i, double lo, double hi, bool lo_open) = 0;
  virtual int integer(std::size_t i, double lo, double hi) = 0;
  virtual bool flag(std::size_t i) = 0;
  virtual std::string text() = 0;
  virtual int sphere(std::size_t i) = 0;  ///< another sphere of the table
  /// A maneuver reference: v.numbers = {number or kNextManeuver}, v.text = as given.
  virtual void maneuver(const ParamDecl& d, ParamValue& v) = 0;
  [[noreturn]] virtual void fail(std::size_t i, const std::string& why) = 0;
  virtual std::string note() const { return ""; }  ///< what the value depends on (bindings)
};

/// Reads one parameter of type d.type from `source` into v.numbers / v.text (empty before).
void read_param(const ParamDecl& d, ParamSource& source, ParamValue& v);

// --- the loader ----------------------------------------------------------------------------------

class TableLoader {
 public:
  TableLoader(const Node& root, Registry& registry, PluginLoader& plugins, PluginMode mode)
      : root_(root), registry_(registry), plugins_(plugins), mode_(mode) {}
  Plan run();

  // table_refs.cpp: what a parameter of sphere `self` in `test` may name.
  /// "next" → kNextManeuver; a number → itself if the test has it; a name → its number (unique).
  /// The test is the owner's: `self`'s, or the sphere d.sphere_param names (in `values`).
  double resolve_maneuver_text(const ParamDecl& d, const std::string& text, const std::vector<ParamValue>& values,
                               const ModuleInfo& info, int self, const RawTest& test, const Node& n) const;
  int read_sphere_id(const Node& n, const Bindings& b, int self) const;

 private:
  // sci_table.cpp
  void load_plugins();
  void build_sphere(RawSphere& rs);
  void build_sequence(int self, const RawTest& rt, const RawManeuver& rm, ManeuverPlan& mp);
  ModuleSpec read_module(int self, const RawTest& rt, const RawManeuver& rm, const Node& item);
  ParamValues read_params(int self, const RawTest& rt, const RawManeuver& rm, const ModuleInfo& info,
                          const std::optional<Node>& params, const Node& item, const Location& where,
                          const std::string& path);
  void instantiate_all();
  // table_read.cpp
  void read_spheres();
  InitPlan read_init(const Node& n);
  RawTest read_test(const Node& t, const RawSphere& rs);
  void expand(const Node& list, const Bindings& b, std::vector<RawManeuver>& out, const Node& top);
  void read_ground();
  // table_refs.cpp
  const RawSphere* raw_sphere(int id) const;
  std::string sphere_list() const;

  const Node root_;
  Registry& registry_;
  PluginLoader& plugins_;
  const PluginMode mode_;
  bool plugins_listed_ = false;
  Plan plan_;
  std::vector<RawSphere> raw_;
};

}  // namespace spheres::sci::table
