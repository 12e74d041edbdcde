// Allowed plugin directories and the permission checks (include/spheres/sci/plugin_policy.hpp).
#include "spheres/sci/plugin_policy.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "spheres/sci/plugin.hpp"

// Set by src/gnc/CMakeLists.txt for this file only.
#ifndef SPHERES_PLUGIN_DIR_FROM_BIN
#error "SPHERES_PLUGIN_DIR_FROM_BIN (the install's plugin folder relative to its bin folder) is not defined"
#endif
#ifndef SPHERES_BUILD_TREE_DIR
#error "SPHERES_BUILD_TREE_DIR is not defined"
#endif
#ifndef SPHERES_BUILD_PLUGIN_DIR
#error "SPHERES_BUILD_PLUGIN_DIR is not defined"
#endif

namespace spheres::sci {
namespace {

namespace fs = std::filesystem;

/// The resolved directory, or "" when it does not exist.
std::string resolved_dir(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::canonical(p, ec);
  if (ec || !fs::is_directory(c, ec)) return "";
  return c.string();
}

std::string running_executable() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? "" : exe.string();
}

/// `path` lies in `dir` or below it (both resolved).
bool within(const std::string& path, const std::string& dir) {
  if (dir == "/") return true;
  return path.size() > dir.size() && path.compare(0, dir.size(), dir) == 0 && path[dir.size()] == '/';
}

std::string octal_mode(mode_t m) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "%04o", static_cast<unsigned>(m & 07777));
  return buf;
}

/// "" when `p` is neither group- nor world-writable, else why not.
std::string writable_problem(const std::string& p, const char* what) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return std::string("cannot stat ") + what + " " + p;
  const char* who = (st.st_mode & S_IWOTH) ? "world-writable" : (st.st_mode & S_IWGRP) ? "group-writable" : nullptr;
  if (!who) return "";
  return std::string(what) + " " + p + " is " + who + " (mode " + octal_mode(st.st_mode) +
         "): whoever may write there could have replaced the plugin";
}

std::string allowed_list(const PluginPolicy& policy) {
  std::string s;
  for (const std::string& r : policy.roots) s += (s.empty() ? "" : ", ") + r;
  return "allowed plugin directories: " + (s.empty() ? std::string("none") : s) +
         " (the table's directory, the install's plugin folder and SPHERES_PLUGIN_PATH)";
}

}  // namespace

std::string install_plugin_dir() {
  const std::string exe = running_executable();
  if (exe.empty()) return "";
  return resolved_dir(fs::path(exe).parent_path() / SPHERES_PLUGIN_DIR_FROM_BIN);
}

std::string build_plugin_dir() {
  const std::string exe = running_executable();
  const std::string tree = resolved_dir(SPHERES_BUILD_TREE_DIR);
  if (exe.empty() || tree.empty() || !within(exe, tree)) return "";
  return resolved_dir(SPHERES_BUILD_PLUGIN_DIR);
}

PluginPolicy PluginPolicy::for_table(const std::string& table_file) {
  PluginPolicy policy;
  auto add = [&](const std::string& dir) {
    if (dir.empty()) return;
    for (const std::string& r : policy.roots)
      if (r == dir) return;
    policy.roots.push_back(dir);
  };
  std::error_code ec;
  add(resolved_dir(fs::absolute(table_file, ec).parent_path()));
  add(install_plugin_dir());
  add(build_plugin_dir());
  if (const char* env = std::getenv("SPHERES_PLUGIN_PATH")) {
    const std::string list = env;
    std::size_t start = 0;
    while (start <= list.size()) {
      const std::size_t end = std::min(list.find(':', start), list.size());
      if (end > start) add(resolved_dir(list.substr(start, end - start)));
      start = end + 1;
    }
  }
  return policy;
}

std::string check_plugin_path(const std::string& path, const PluginPolicy& policy) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw PluginError(PluginError::Code::NotFound, "plugin '" + path + "': no such file");
  const std::string resolved = fs::canonical(path, ec).string();
  if (ec || !fs::is_regular_file(resolved, ec))
    throw PluginError(PluginError::Code::NotFound, "plugin '" + path + "': not a regular file");
  const std::string shown = resolved == path ? "plugin '" + path + "'" : "plugin '" + path + "' (" + resolved + ")";
  std::string refusal;
  for (const std::string& root : policy.roots) {
    if (!within(resolved, root)) continue;
    // The file, then each directory up to and including the allowed one.
    std::string problem = writable_problem(resolved, "file");
    for (fs::path dir = fs::path(resolved).parent_path(); problem.empty(); dir = dir.parent_path()) {
      problem = writable_problem(dir.string(), "directory");
      if (dir.string() == root || dir == dir.parent_path()) break;
    }
    if (problem.empty()) return resolved;
    if (refusal.empty()) refusal = problem;
  }
  if (!refusal.empty())
    throw PluginError(PluginError::Code::NotAllowed, shown + ": refused: " + refusal + "; " + allowed_list(policy));
  throw PluginError(PluginError::Code::NotAllowed,
                    shown + ": refused: not in an allowed plugin directory; " + allowed_list(policy));
}

}  // namespace spheres::sci
