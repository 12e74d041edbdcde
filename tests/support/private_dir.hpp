// A private scratch directory (mode 0700, from mkdtemp) for tests that place plugins and tables:
// the plugin loader refuses group- or world-writable directories such as /tmp itself. Removed,
// with everything in it, when the object goes out of scope.
#pragma once

#include <stdlib.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace spheres::test {

class PrivateDir {
 public:
  PrivateDir() {
    std::string templ = (std::filesystem::temp_directory_path() / "spheres-private-XXXXXX").string();
    if (!mkdtemp(templ.data())) throw std::runtime_error("mkdtemp failed for " + templ);
    path_ = templ;
  }
  ~PrivateDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  PrivateDir(const PrivateDir&) = delete;
  PrivateDir& operator=(const PrivateDir&) = delete;

  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

  /// Writes `text` to `name` (relative to the directory); returns the full path.
  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = *this / name;
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::ofstream(p) << text;
    return p;
  }
  /// Copies the file `from` to `name`; returns the full path.
  std::string copy(const std::string& from, const std::string& name) const {
    const std::string p = *this / name;
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::filesystem::copy_file(from, p, std::filesystem::copy_options::overwrite_existing);
    return p;
  }

 private:
  std::string path_;
};

/// chmod that throws, for readable test set-up.
inline void set_mode(const std::string& path, mode_t mode) {
  if (::chmod(path.c_str(), mode) != 0) throw std::runtime_error("chmod failed for " + path);
}

}  // namespace spheres::test
