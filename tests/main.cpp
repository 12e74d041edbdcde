// Catch2's main for every test executable: runs the session, then removes the run's scratch
// folders (support/scratch.hpp) when it passed, or names them. (Not a Catch event listener: with
// one, Catch builds every passing assertion's stats, which allocates inside the allocation guards
// of tests/executive/test_no_allocation.cpp.)
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <mutex>
#include <system_error>

#include "support/scratch.hpp"

namespace spheres::test {
namespace {

struct Registry {
  std::mutex mutex;
  std::vector<std::filesystem::path> roots;
};
Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

std::filesystem::path scratch_root(const std::string& prefix) {
  const std::filesystem::path root = std::filesystem::temp_directory_path() / (prefix + "-" + std::to_string(::getpid()));
  std::filesystem::create_directories(root);
  Registry& r = registry();
  const std::lock_guard<std::mutex> lock(r.mutex);
  if (std::find(r.roots.begin(), r.roots.end(), root) == r.roots.end()) r.roots.push_back(root);
  return root;
}

std::string scratch_dir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path p = scratch_root(prefix) / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

std::vector<std::filesystem::path> scratch_roots() {
  Registry& r = registry();
  const std::lock_guard<std::mutex> lock(r.mutex);
  return r.roots;
}

}  // namespace spheres::test

int main(int argc, char* argv[]) {
  const int rc = Catch::Session().run(argc, argv);
  for (const auto& root : spheres::test::scratch_roots()) {
    if (rc != 0) {
      std::fprintf(stderr, "scratch folder kept: %s\n", root.string().c_str());
      continue;
    }
    std::error_code ec;
    std::filesystem::remove_all(root, ec);
  }
  return rc;
}
