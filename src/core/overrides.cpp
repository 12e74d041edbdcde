#include "spheres/config/overrides.hpp"

#include <cctype>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace spheres::config {
namespace {

using Step = std::variant<std::string, std::size_t>;  // a map key or a list index

std::vector<Step> parse_key_path(const std::string& path, const Node& root) {
  const auto bad = [&](const std::string& why) -> void {
    throw ConfigError(Location{root.file(), 0, 0}, path, "bad override key path: " + why);
  };
  std::vector<Step> steps;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '[') {
      const std::size_t close = path.find(']', i);
      if (close == std::string::npos || close == i + 1) bad("'[' without an index and ']'");
      std::size_t index = 0;
      for (std::size_t k = i + 1; k < close; ++k) {
        if (!std::isdigit(static_cast<unsigned char>(path[k]))) bad("an index is a number of digits");
        if (index > 1000000) bad("index too large");
        index = index * 10 + static_cast<std::size_t>(path[k] - '0');
      }
      if (steps.empty()) bad("a key path starts with a key");
      steps.emplace_back(index);
      i = close + 1;
      if (i < path.size() && path[i] != '.' && path[i] != '[') bad("expected '.' or '[' after ']'");
      if (i < path.size() && path[i] == '.') ++i;
      if (i == path.size() && path.back() == '.') bad("a key path does not end with '.'");
      continue;
    }
    const std::size_t end = path.find_first_of(".[]", i);
    const std::string key = path.substr(i, end == std::string::npos ? std::string::npos : end - i);
    if (key.empty()) bad("an empty key");
    if (end != std::string::npos && path[end] == ']') bad("']' without '['");
    steps.emplace_back(key);
    i = end == std::string::npos ? path.size() : end;
    if (i < path.size() && path[i] == '.') {
      ++i;
      if (i == path.size()) bad("a key path does not end with '.'");
    }
  }
  if (steps.empty()) bad("it is empty");
  return steps;
}

// A fresh copy of `v` without positions: a value that replaces a node of another shape has no
// place in the file, so its errors name the key path alone (not the position in --set's text).
YAML::Node rebuild(const YAML::Node& v) {
  switch (v.Type()) {
    case YAML::NodeType::Scalar: {
      YAML::Node n(v.Scalar());
      n.SetTag(v.Tag());
      return n;
    }
    case YAML::NodeType::Sequence: {
      YAML::Node n(YAML::NodeType::Sequence);
      for (const YAML::Node& e : v) n.push_back(rebuild(e));
      return n;
    }
    case YAML::NodeType::Map: {
      YAML::Node n(YAML::NodeType::Map);
      for (const auto& kv : v) n[kv.first.Scalar()] = rebuild(kv.second);
      return n;
    }
    default: return YAML::Node(YAML::NodeType::Null);
  }
}

// Writes `src` into `dst`, in place where the shapes agree (the node keeps its mark: yaml-cpp's
// scalar assignment changes the node's value, not the node), replacing it where they do not.
void assign(YAML::Node dst, const YAML::Node& src) {
  if (src.IsScalar() && (dst.IsScalar() || dst.IsNull())) {
    dst = src.Scalar();
    dst.SetTag(src.Tag());  // a number over a quoted expression ("${0.4 * k}") is plain again
  } else if (src.IsSequence() && dst.IsSequence() && src.size() == dst.size()) {
    for (std::size_t i = 0; i < src.size(); ++i) assign(dst[i], src[i]);
  } else if (src.IsMap() && dst.IsMap()) {
    for (const auto& kv : src) {
      const std::string key = kv.first.Scalar();
      const YAML::Node& cdst = dst;
      if (cdst[key].IsDefined())
        assign(dst[key], kv.second);
      else
        dst[key] = rebuild(kv.second);
    }
  } else {
    dst = rebuild(src);  // Node assignment: the tree's node now refers to the new value
  }
}

std::string step_text(const Step& s) {
  return std::holds_alternative<std::string>(s) ? "key '" + std::get<std::string>(s) + "'"
                                                 : "index " + std::to_string(std::get<std::size_t>(s));
}

void apply_one(const Node& root, const Override& o) {
  if (!o.value.IsDefined() || o.value.IsNull())
    throw ConfigError(Location{root.file(), 0, 0}, o.key_path, "an override needs a value");
  const std::vector<Step> steps = parse_key_path(o.key_path, root);
  // Never `Node a = ...; a = b;`: assigning a yaml-cpp node rebinds the document's node itself.
  std::vector<Node> chain{root};
  chain.reserve(steps.size() + 1);
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const bool last = i + 1 == steps.size();
    const Node& at = chain.back();
    const std::string where = "override " + o.key_path + ": ";
    if (const auto* key = std::get_if<std::string>(&steps[i])) {
      if (!at.is_map()) at.fail(where + "there is no " + step_text(steps[i]) + " here: this is not a map");
      if (auto next = at.find(*key)) {
        chain.push_back(*next);
        continue;
      }
      if (!last) {
        std::vector<std::string> keys;
        for (const auto& kv : at.entries()) keys.push_back(kv.first);
        std::string hint;
        for (const std::string& n : nearest_names(*key, keys)) hint += (hint.empty() ? " (did you mean " : ", ") + n;
        at.fail(where + "there is no key '" + *key + "' here" + (hint.empty() ? "" : hint + "?)"));
      }
      YAML::Node map = at.yaml();  // shares the document's node
      map[*key] = rebuild(o.value);
      return;
    }
    const std::size_t index = std::get<std::size_t>(steps[i]);
    if (!at.is_sequence()) at.fail(where + "there is no index " + std::to_string(index) + " here: this is not a list");
    if (index >= at.size())
      at.fail(where + "index " + std::to_string(index) + " is out of range: the list has " + std::to_string(at.size()) +
              (at.size() == 1 ? " element" : " elements"));
    chain.push_back(at[index]);
  }
  assign(chain.back().yaml(), o.value);
}

}  // namespace

Override parse_override(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw std::invalid_argument("expected KEY.PATH=VALUE, got '" + one_line(text) + "'");
  Override o;
  o.key_path = text.substr(0, eq);
  try {
    o.value = YAML::Load(text.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument("the value of '" + one_line(o.key_path) + "' is not YAML: " + e.msg);
  }
  if (o.value.IsNull()) throw std::invalid_argument("'" + one_line(o.key_path) + "' needs a value");
  return o;
}

void apply_overrides(const Node& root, const std::vector<Override>& overrides) {
  for (const Override& o : overrides) apply_one(root, o);
}

}  // namespace spheres::config
