#include "spheres/config/yaml_node.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <set>
#include <sstream>

namespace spheres::config {
namespace {

Location to_location(const std::string& file, const YAML::Mark& mark) {
  Location loc{file, 0, 0};
  if (mark.line >= 0) {  // yaml-cpp marks are 0-based; messages are 1-based
    loc.line = mark.line + 1;
    loc.column = mark.column + 1;
  }
  return loc;
}

std::string describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: return "a map";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Null: return "nothing (null)";
    case YAML::NodeType::Scalar: return "'" + n.Scalar() + "'";
    default: return "an undefined value";
  }
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0U : 1U)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string join_hint(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s;
}

}  // namespace

std::string format_number(double x) {
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

std::string Location::str() const {
  if (line <= 0) return file;
  return file + ":" + std::to_string(line) + ":" + std::to_string(column);
}

std::string one_line(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (u < 0x20 || u == 0x7f) {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[u >> 4];
      out += hex[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

ConfigError::ConfigError(Location where, std::string key_path, std::string message)
    : std::runtime_error(one_line(where.str() + ": " + (key_path.empty() ? std::string() : key_path + ": ") + message)),
      where_(std::move(where)),
      key_path_(std::move(key_path)),
      message_(std::move(message)) {}

bool Range::contains(double x) const {
  const bool lo = min_inclusive ? x >= min : x > min;
  const bool hi = max_inclusive ? x <= max : x < max;
  return lo && hi;
}

std::string Range::str() const {
  const std::string lo = min <= -1e300 ? "-inf" : format_number(min);
  const std::string hi = max >= 1e300 ? "inf" : format_number(max);
  return std::string(min_inclusive ? "[" : "(") + lo + ", " + hi + (max_inclusive ? "]" : ")");
}

Node::Node(YAML::Node node, std::shared_ptr<const std::string> file, std::string path)
    : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

Node Node::load_file(const std::string& path) {
  // Only a regular file of bounded size: `validate /dev/zero` once read until memory ran out, and
  // a FIFO would block. The size is checked on the open descriptor (no race with a swap of the
  // name) and the read stops at the cap whatever the file grows to meanwhile.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw ConfigError(Location{path, 0, 0}, "", std::string("cannot open file: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw ConfigError(Location{path, 0, 0}, "", std::string("cannot stat file: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw ConfigError(Location{path, 0, 0}, "", "not a regular file");
  if (st.st_size > static_cast<off_t>(kMaxFileBytes))
    throw ConfigError(Location{path, 0, 0}, "", "file too large (" + std::to_string(st.st_size) + " bytes; the limit is " +
                                                    std::to_string(kMaxFileBytes) + ")");
  std::string text;
  text.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  for (;;) {
    if (got == text.size()) {
      if (text.size() >= kMaxFileBytes + 1) break;
      text.resize(std::min<std::size_t>(kMaxFileBytes + 1, text.size() + 65536));
    }
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw ConfigError(Location{path, 0, 0}, "", std::string("cannot read file: ") + std::strerror(errno));
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  if (got > kMaxFileBytes)
    throw ConfigError(Location{path, 0, 0}, "", "file too large (it grew past the limit of " + std::to_string(kMaxFileBytes) + " bytes)");
  text.resize(got);
  return load_string(text, path);
}

Node Node::load_string(const std::string& text, const std::string& name) {
  auto file = std::make_shared<const std::string>(name);
  try {
    YAML::Node root = YAML::Load(text);
    if (!root.IsMap())
      throw ConfigError(Location{name, 1, 1}, "", "expected a YAML map at the top level, got " + describe(root));
    return Node(root, file, "");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(to_location(name, e.mark), "", "YAML syntax error: " + e.msg);
  }
}

Location Node::location() const { return to_location(*file_, node_.Mark()); }

void Node::fail(const std::string& message) const { throw ConfigError(location(), path_, message); }

Node Node::child(const YAML::Node& n, const std::string& suffix) const {
  return Node(n, file_, path_ + suffix);
}

void Node::expect_map() const {
  if (!node_.IsMap()) fail("expected a map, got " + describe(node_));
}
void Node::expect_sequence() const {
  if (!node_.IsSequence()) fail("expected a list, got " + describe(node_));
}
void Node::expect_scalar(const char* what) const {
  if (!node_.IsScalar()) fail(std::string("expected ") + what + ", got " + describe(node_));
}
// A number, an integer or a boolean is written plain: yaml-cpp converts "0.8" (quoted) like 0.8,
// so without this a string would fly as a gain. A quoted scalar carries the non-specific tag "!",
// an explicit !!str the string tag.
void Node::expect_plain_scalar(const char* what) const {
  expect_scalar(what);
  const std::string& tag = node_.Tag();
  const bool str_tag = tag.size() >= 4 && tag.compare(tag.size() - 4, 4, ":str") == 0;
  if (tag == "!" || str_tag)
    fail(std::string("expected ") + what + ", got the string " + describe(node_) + " (write it without quotes)");
}

std::optional<Node> Node::find(const std::string& key) const {
  expect_map();
  const YAML::Node& self = node_;
  const YAML::Node n = self[key];
  if (!n.IsDefined()) return std::nullopt;
  return child(n, path_.empty() ? key : "." + key);
}

Node Node::at(const std::string& key) const {
  auto n = find(key);
  if (!n) fail("missing required key '" + key + "'");
  return *n;
}

void Node::expect_keys(std::initializer_list<const char*> allowed) const {
  expect_keys(std::vector<std::string>(allowed.begin(), allowed.end()));
}

void Node::expect_keys(const std::vector<std::string>& allowed) const {
  expect_map();
  std::set<std::string> seen;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.Scalar();
    const std::string key_path = path_.empty() ? key : path_ + "." + key;
    const Location where = to_location(*file_, it->first.Mark());
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      const auto near = nearest_names(key, allowed);
      throw ConfigError(where, key_path,
                        "unknown key '" + key + "'" +
                            (near.empty() ? "" : " (did you mean " + join_hint(near) + "?)"));
    }
    if (!seen.insert(key).second) throw ConfigError(where, key_path, "key '" + key + "' appears twice");
  }
}

std::vector<std::pair<std::string, Node>> Node::entries() const {
  expect_map();
  std::vector<std::pair<std::string, Node>> out;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.Scalar();
    out.emplace_back(key, child(it->second, path_.empty() ? key : "." + key));
  }
  return out;
}

std::size_t Node::size() const {
  expect_sequence();
  return node_.size();
}

Node Node::operator[](std::size_t i) const {
  expect_sequence();
  if (i >= node_.size()) fail("index " + std::to_string(i) + " out of range");
  return child(node_[i], "[" + std::to_string(i) + "]");
}

std::vector<Node> Node::elements() const {
  std::vector<Node> out;
  const std::size_t n = size();
  for (std::size_t i = 0; i < n; ++i) out.push_back((*this)[i]);
  return out;
}

namespace {

// A plain, untagged scalar that std::from_chars reads whole as a finite number that is normal (or
// zero): what yaml-cpp's conversion (a std::stringstream, ~1 µs a number) gives for it too, the
// same correctly rounded double, at a twentieth of the cost (the PADS bias table alone has 648).
// Anything else ("+1", "1e400", a denormal, ".inf", a tag, a quoted string) goes the long way, with
// its messages.
bool plain_double(const YAML::Node& n, double& x) {
  if (!n.IsScalar() || n.Tag() != "?") return false;
  const std::string& s = n.Scalar();
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, x, std::chars_format::general);
  if (r.ec != std::errc() || r.ptr != end) return false;
  const int kind = std::fpclassify(x);
  return kind == FP_NORMAL || kind == FP_ZERO;
}

}  // namespace

double Node::as_double(const Range& range) const {
  double x = 0.0;
  if (plain_double(node_, x) && range.contains(x)) return x;
  expect_plain_scalar("a number");
  try {
    x = node_.as<double>();
  } catch (const YAML::BadConversion&) {
    fail("expected a number, got " + describe(node_));
  }
  if (!std::isfinite(x)) fail("expected a finite number, got " + describe(node_));
  // Below 2.2e-308 a double loses precision (and divisions by it overflow): never a physical value.
  if (std::fpclassify(x) == FP_SUBNORMAL) fail("expected a number, got the denormal " + describe(node_));
  if (!range.contains(x)) fail("value " + format_number(x) + " is out of range " + range.str());
  return x;
}

int Node::as_int(int min, int max) const {
  expect_plain_scalar("an integer");
  long long x = 0;
  try {
    x = node_.as<long long>();
  } catch (const YAML::BadConversion&) {
    fail("expected an integer, got " + describe(node_));
  }
  if (x < min || x > max)
    fail("value " + std::to_string(x) + " is out of range [" + std::to_string(min) + ", " +
         std::to_string(max) + "]");
  return static_cast<int>(x);
}

bool Node::as_bool() const {
  expect_plain_scalar("true or false");
  try {
    return node_.as<bool>();
  } catch (const YAML::BadConversion&) {
    fail("expected true or false, got " + describe(node_));
  }
}

std::string Node::as_string() const {
  expect_scalar("a string");
  return node_.Scalar();
}

std::string Node::as_enum(std::initializer_list<const char*> choices) const {
  const std::string s = as_string();
  std::vector<std::string> names(choices.begin(), choices.end());
  if (std::find(names.begin(), names.end(), s) == names.end())
    fail("'" + s + "' is not one of: " + join_hint(names));
  return s;
}

Eigen::VectorXd Node::as_vector(int n, const Range& element_range) const {
  expect_sequence();
  if (static_cast<int>(node_.size()) != n)
    fail("expected a list of " + std::to_string(n) + " numbers, got " + std::to_string(node_.size()));
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) {
    // The element's own Node (its key path, for a message) only when the quick read is not enough.
    const auto k = static_cast<std::size_t>(i);
    if (!plain_double(node_[k], v[i]) || !element_range.contains(v[i])) v[i] = (*this)[k].as_double(element_range);
  }
  return v;
}

Vec3 Node::as_vec3(const Range& element_range) const { return as_vector(3, element_range); }

Vec3 Node::as_unit_vec3(double tolerance) const {
  const Vec3 v = as_vec3();
  if (std::fabs(v.norm() - 1.0) > tolerance)
    fail("expected a unit vector, got length " + format_number(v.norm()));
  return v;
}

Eigen::MatrixXd Node::as_matrix(int rows, int cols) const {
  expect_sequence();
  const std::string shape = std::to_string(rows) + "x" + std::to_string(cols);
  if (static_cast<int>(node_.size()) != rows)
    fail("expected a " + shape + " matrix (a list of " + std::to_string(rows) + " rows), got " +
         std::to_string(node_.size()) + " rows");
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const Node row = (*this)[static_cast<std::size_t>(r)];
    if (!row.is_sequence() || static_cast<int>(row.node_.size()) != cols)
      row.fail("expected a row of " + std::to_string(cols) + " numbers for a " + shape + " matrix");
    m.row(r) = row.as_vector(cols).transpose();
  }
  return m;
}

std::vector<std::string> nearest_names(const std::string& name, const std::vector<std::string>& known,
                                       std::size_t max) {
  std::vector<std::pair<std::size_t, std::string>> scored;
  const std::size_t limit = std::max<std::size_t>(2, name.size() / 2);
  for (const auto& k : known) {
    const std::size_t d = edit_distance(name, k);
    if (d <= limit) scored.emplace_back(d, k);
  }
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (std::size_t i = 0; i < scored.size() && i < max; ++i) out.push_back(scored[i].second);
  return out;
}

}  // namespace spheres::config
