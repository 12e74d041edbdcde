// A run's configuration files, each parsed once, and parsed ahead on threads of their own.
//
// Why: the flight software and the plant read the same vehicle and test-bed files, and yaml-cpp
// takes about 1.5 ms for a 5 KB file (3 ms for the PADS bias table): example 3's load had parsed
// 31 KB for 23 KB of files, one file after another, and took a quarter of the whole process
// (issue 15's "within 1.3x of the flight's own time"). A loader that knows which files a table
// names prefetch()es them; they parse on other threads while it reads the table itself, and
// load() hands each one over, parsed once.
//
// What does not change: load() gives the Node, or throws the ConfigError, that Node::load_file
// would. A prefetch never throws; a file it could not read fails when (and only if) it is
// loaded, so errors keep coming in the order the loader reads. Each document is read by the
// loading thread only once handed over (a future's get() orders it after its parse); the threads
// never share a YAML tree, whose const reads yaml-cpp does not promise to be thread-safe.
//
// Not real-time: only for setting a run up.
#pragma once

#include <future>
#include <map>
#include <string>

#include "spheres/config/yaml_node.hpp"

namespace spheres::config {

class Documents {
 public:
  Documents() = default;
  Documents(const Documents&) = delete;
  Documents& operator=(const Documents&) = delete;
  ~Documents();  ///< waits for the parses still running (their results are dropped)

  /// Starts parsing `path` on a thread of its own, unless it is known already.
  void prefetch(const std::string& path);
  /// The parsed file: the prefetched one, the one loaded before, or parsed now.
  Node load(const std::string& path);
  std::size_t parses() const { return docs_.size(); }  ///< files parsed or being parsed

 private:
  std::map<std::string, std::shared_future<Node>> docs_;
};

/// docs ? docs->load(path) : Node::load_file(path): for the loaders that take an optional set.
Node load_document(const std::string& path, Documents* docs);

}  // namespace spheres::config
