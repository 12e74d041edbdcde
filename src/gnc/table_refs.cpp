// References inside a maneuver table (table_loader.hpp): a parameter that names another sphere
// (it must be in the table and not the sphere itself) or a maneuver (next, a number the test has,
// or a unique name; a maneuver of another sphere's same-numbered test when the module's sphere
// parameter names one, as send_terminate and force_terminate do, B.3.4 and B.3.6).
#include <cstdlib>

#include "table_loader.hpp"

namespace spheres::sci::table {

const RawSphere* TableLoader::raw_sphere(int id) const {
  for (const RawSphere& rs : raw_)
    if (rs.id == id) return &rs;
  return nullptr;
}

std::string TableLoader::sphere_list() const {
  std::vector<std::string> ids;
  for (const RawSphere& rs : raw_) ids.push_back(std::to_string(rs.id));
  return join(ids);
}

int TableLoader::read_sphere_id(const Node& n, const Bindings& b, int self) const {
  const int id = read_integer(n, b, 1, kMaxSpheres);
  if (!raw_sphere(id)) n.fail("sphere " + std::to_string(id) + " is not in this table (spheres: " + sphere_list() + ")");
  if (id == self) n.fail("sphere " + std::to_string(id) + " is this sphere; name another one");
  return id;
}

double TableLoader::resolve_maneuver_text(const ParamDecl& d, const std::string& text, const std::vector<ParamValue>& values,
                                          const ModuleInfo& info, int self, const RawTest& own_test, const Node& n) const {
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

}  // namespace spheres::sci::table
