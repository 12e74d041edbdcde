#include "spheres/config/documents.hpp"

namespace spheres::config {

Documents::~Documents() {
  for (auto& [path, doc] : docs_)
    if (doc.valid()) doc.wait();
}

void Documents::prefetch(const std::string& path) {
  if (docs_.count(path)) return;
  try {
    docs_.emplace(path, std::async(std::launch::async, [path] { return Node::load_file(path); }).share());
  } catch (const std::system_error&) {
    // No thread to be had: load() parses it when asked, as without a prefetch.
  }
}

Node load_document(const std::string& path, Documents* docs) { return docs ? docs->load(path) : Node::load_file(path); }

Node Documents::load(const std::string& path) {
  auto it = docs_.find(path);
  if (it == docs_.end()) {
    std::promise<Node> parsed;
    it = docs_.emplace(path, parsed.get_future().share()).first;
    try {
      parsed.set_value(Node::load_file(path));
    } catch (...) {
      parsed.set_exception(std::current_exception());
    }
  }
  return it->second.get();  // the Node, or load_file's ConfigError again
}

}  // namespace spheres::config
