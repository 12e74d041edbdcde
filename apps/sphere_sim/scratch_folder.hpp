// A benchmark's private temporary folder: made unique under the system's temporary directory
// (mkdtemp) and removed with everything in it on every way out, an error's too.
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

namespace spheres::app {

class ScratchFolder {
 public:
  /// `prefix`: the folder's name before the six random characters (e.g. "spheres-speed-").
  explicit ScratchFolder(const std::string& prefix) {
    const std::filesystem::path tmp = std::filesystem::temp_directory_path();
    std::string name = (tmp / (prefix + "XXXXXX")).string();
    if (!mkdtemp(name.data())) throw std::runtime_error("cannot make a temporary folder in " + tmp.string());
    path_ = name;
  }
  ~ScratchFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;

  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace spheres::app
