// Scratch folders of a test process. scratch_root("spheres-x") is /tmp/spheres-x-<pid>, made on
// first use and registered; when the run ends with every test case passed, tests/main.cpp
// removes every registered folder, so a green suite leaves nothing in /tmp. A run with a failure
// keeps them and names them on stderr: the processes' logs are what explain it.
// (ctest runs each test case as its own process, so a folder holds one test case's files.)
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace spheres::test {

/// /tmp/<prefix>-<pid> (created, and registered for removal after a passing run).
std::filesystem::path scratch_root(const std::string& prefix);
/// scratch_root(prefix) / name, emptied first: a fresh folder for one session's files.
std::string scratch_dir(const std::string& prefix, const std::string& name);
/// The folders scratch_root has registered in this process.
std::vector<std::filesystem::path> scratch_roots();

}  // namespace spheres::test
