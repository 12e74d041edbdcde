#include "spheres/util/run_directory.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace spheres::util {
namespace {

namespace fs = std::filesystem;

bool starts_with(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }
bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

// "12" → true: the digits of sphere ids, test numbers and file counters.
bool all_digits(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  return true;
}

// sphereN_testT_K + `ext`, as exec::CsvSink names its files (and the plot script their PNGs).
bool is_telemetry_name(const std::string& name, const std::string& ext) {
  if (!starts_with(name, "sphere") || !ends_with(name, ext)) return false;
  const std::string core = name.substr(6, name.size() - 6 - ext.size());  // N_testT_K
  const auto a = core.find("_test");
  if (a == std::string::npos) return false;
  const auto b = core.find('_', a + 5);
  if (b == std::string::npos) return false;
  return all_digits(core.substr(0, a)) && all_digits(core.substr(a + 5, b - a - 5)) && all_digits(core.substr(b + 1));
}

}  // namespace

bool RunDirectory::is_run_output(const std::string& name) {
  if (name == "summary.json" || name == "summary.json.tmp") return true;
  if (is_telemetry_name(name, ".csv")) return true;
  // Raw session logs: sphereN.rawlog and sphereN.truth.rawlog (exec::raw_log_path).
  for (const char* ext : {".truth.rawlog", ".rawlog"})
    if (starts_with(name, "sphere") && ends_with(name, ext) && all_digits(name.substr(6, name.size() - 6 - std::strlen(ext))))
      return true;
  return false;
}

RunDirectory::RunDirectory(std::string path, Reuse reuse, std::string option) : path_(std::move(path)) {
  const std::string who = option + " " + path_;
  std::error_code ec;
  fs::create_directories(path_, ec);
  if (ec) throw RunDirectoryError(who + ": cannot create the folder: " + ec.message());
  if (!fs::is_directory(path_, ec)) throw RunDirectoryError(who + ": not a folder");
  // The lock first, so that two runs never clear or fill one folder at the same time. flock is
  // released by the kernel when the holder dies: a lock file left by a killed run locks nothing.
  const std::string lock = path_ + "/" + kLockName;
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) throw RunDirectoryError(who + ": cannot write into the folder: " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    char pid[32] = {};
    const ssize_t n = ::pread(lock_fd_, pid, sizeof pid - 1, 0);
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw RunDirectoryError(who + ": another run is writing into this folder" +
                            (n > 0 ? " (pid " + std::string(pid, static_cast<std::size_t>(n)) + ")" : std::string()));
  }
  const std::string me = std::to_string(::getpid());
  if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, me.data(), me.size(), 0) != static_cast<ssize_t>(me.size())) {
    const int err = errno;
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw RunDirectoryError(who + ": cannot write into the folder: " + std::strerror(err));
  }

  std::vector<std::string> others;
  std::vector<fs::path> ours;
  for (const fs::path& dir : {fs::path(path_), fs::path(path_) / "plots"}) {
    if (dir != fs::path(path_) && !fs::is_directory(fs::symlink_status(dir, ec))) continue;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      if (dir == fs::path(path_) && (name == kLockName || name == "plots")) continue;
      const bool regular = e.symlink_status(ec).type() == fs::file_type::regular;
      const bool output = dir == fs::path(path_) ? is_run_output(name) : is_telemetry_name(name, ".png");
      if (output && regular) ours.push_back(e.path());
      else others.push_back(e.path().string());
    }
  }
  if (reuse == Reuse::RefuseNonEmpty && (!ours.empty() || !others.empty())) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    const std::size_t n = ours.size() + others.size();
    throw RunDirectoryError(who + ": the folder is not empty (" + std::to_string(n) + (n == 1 ? " entry" : " entries") +
                            "): name a new folder, or give --force to replace an earlier run's files");
  }
  for (const fs::path& p : ours) {
    if (!fs::remove(p, ec) && ec) {
      ::close(lock_fd_);
      lock_fd_ = -1;
      throw RunDirectoryError(who + ": cannot remove the earlier run's " + p.string() + ": " + ec.message());
    }
    removed_.push_back(p.string());
  }
}

// The lock file stays: removing it would let a run that opened it just before lock an unlinked
// file while a third run creates and locks a new one. It is hidden and counts as no content.
RunDirectory::~RunDirectory() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

}  // namespace spheres::util
