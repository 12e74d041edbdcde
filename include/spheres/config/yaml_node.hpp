// Located YAML reading: every value read through config::Node knows its file, 1-based line and
// column and its key path, so that every configuration problem is reported as
//   file:line:column: key.path[3].sub: what is wrong
// and nothing is silently defaulted (docs/DESIGN.md, "bad input"). Used for vehicles, testbeds and
// maneuver tables alike.
#pragma once

#include <cstddef>
#include <initializer_list>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

#include "spheres/math/types.hpp"

namespace spheres::config {

class Documents;  // a run's files parsed once (documents.hpp)

/// Where something is in a configuration file. line/column are 1-based; 0 means unknown.
struct Location {
  std::string file;
  int line = 0;
  int column = 0;
  std::string str() const;  ///< "file:line:column" (or "file" when the position is unknown)
};

/// `text` with every control character written as an escape (\n, \t, \x1b, ...): a file name,
/// key or value from the user can neither break the one-line error contract nor send escape
/// sequences to the terminal.
std::string one_line(const std::string& text);

/// A number as every configuration message writes it: 10 significant digits, no trailing zeros
/// ("0.1", "1.118033989", "1e-06"). The one formatter of the table, vehicle and test-bed errors.
std::string format_number(double x);

/// A configuration problem. what() is the one-line message "file:line:col: key.path: message",
/// escaped with one_line; message() and key_path() are the raw text.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(Location where, std::string key_path, std::string message);
  const Location& where() const { return where_; }
  const std::string& key_path() const { return key_path_; }
  const std::string& message() const { return message_; }

 private:
  Location where_;
  std::string key_path_;
  std::string message_;
};

/// Closed or half-open interval a numeric value must lie in.
struct Range {
  double min = -1e300;
  double max = 1e300;
  bool min_inclusive = true;
  bool max_inclusive = true;
  static Range any() { return {}; }
  static Range positive() { return {0.0, 1e300, false, true}; }
  static Range non_negative() { return {0.0, 1e300, true, true}; }
  static Range closed(double lo, double hi) { return {lo, hi, true, true}; }
  bool contains(double x) const;
  std::string str() const;  ///< e.g. "(0, 1]"
};

/// A YAML node together with its source file and key path. Cheap to copy.
class Node {
 public:
  /// The largest input file accepted [bytes]: tables, vehicles and test beds are a few KB.
  static constexpr std::size_t kMaxFileBytes = 16u << 20;
  /// Parses a regular file of at most kMaxFileBytes; a missing file, anything else (a device, a
  /// FIFO, a directory), a larger file or a YAML syntax error throws ConfigError with the location.
  static Node load_file(const std::string& path);
  /// Parses text; `name` stands for the file name in messages.
  static Node load_string(const std::string& text, const std::string& name);

  const std::string& path() const { return path_; }
  const std::string& file() const { return *file_; }
  Location location() const;
  const YAML::Node& yaml() const { return node_; }

  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  bool is_scalar() const { return node_.IsScalar(); }
  bool is_null() const { return node_.IsNull(); }

  // --- maps -----------------------------------------------------------------------------------
  /// Required key; its absence is reported at this (the parent) node's location.
  Node at(const std::string& key) const;
  /// Optional key.
  std::optional<Node> find(const std::string& key) const;
  bool has(const std::string& key) const { return find(key).has_value(); }
  /// Throws on a key outside `allowed` (naming the nearest allowed ones) and on a repeated key.
  void expect_keys(std::initializer_list<const char*> allowed) const;
  void expect_keys(const std::vector<std::string>& allowed) const;
  /// The map's entries in file order (this node must be a map).
  std::vector<std::pair<std::string, Node>> entries() const;

  // --- sequences ------------------------------------------------------------------------------
  std::size_t size() const;  ///< number of elements (this node must be a sequence)
  Node operator[](std::size_t i) const;
  std::vector<Node> elements() const;

  // --- scalars --------------------------------------------------------------------------------
  /// A plain (unquoted) scalar: finite, not denormal, within range.
  double as_double(const Range& range = Range::any()) const;
  int as_int(int min, int max) const;
  bool as_bool() const;
  std::string as_string() const;
  std::string as_enum(std::initializer_list<const char*> choices) const;

  // --- small vectors and matrices -------------------------------------------------------------
  Vec3 as_vec3(const Range& element_range = Range::any()) const;
  Vec3 as_unit_vec3(double tolerance = 1e-6) const;  ///< a direction; |v| must be 1 within tol
  Eigen::VectorXd as_vector(int n, const Range& element_range = Range::any()) const;
  /// rows×cols from a list of rows ([[a, b], [c, d]]).
  Eigen::MatrixXd as_matrix(int rows, int cols) const;

  /// Throws ConfigError at this node.
  [[noreturn]] void fail(const std::string& message) const;

 private:
  Node(YAML::Node node, std::shared_ptr<const std::string> file, std::string path);
  Node child(const YAML::Node& n, const std::string& suffix) const;
  void expect_map() const;
  void expect_sequence() const;
  void expect_scalar(const char* what) const;
  void expect_plain_scalar(const char* what) const;  ///< a scalar, not quoted (numbers, booleans)

  YAML::Node node_;
  std::shared_ptr<const std::string> file_;
  std::string path_;
};

/// Up to `max` names from `known` closest to `name` (edit distance), for "did you mean" hints.
std::vector<std::string> nearest_names(const std::string& name, const std::vector<std::string>& known,
                                       std::size_t max = 3);

}  // namespace spheres::config
