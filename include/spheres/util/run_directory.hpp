// The folder a run writes its files into (telemetry CSVs, summary.json, raw logs), prepared before
// anything flies: created if missing, locked for the run so that a second run
// into the same folder is refused instead of interleaving its files with this one's, and either
// required to be empty or cleared of the files an earlier run of spheres wrote there, so that no
// stale CSV is mixed into this run's plots.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace spheres::util {

/// A folder that cannot be used for a run: bad environment or bad input (exit code 2).
class RunDirectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class RunDirectory {
 public:
  enum class Reuse {
    RefuseNonEmpty,  ///< an explicit --out: it must be empty (or absent)
    ReplaceOurs,     ///< --force, or the default out/<table>: earlier runs' files are removed first
  };
  /// `option` names the command-line option in messages ("--out"). Throws RunDirectoryError
  /// naming the folder and the reason: cannot be created (not a folder, no permission, name too
  /// long), not empty under RefuseNonEmpty, or locked by another run (its pid given).
  RunDirectory(std::string path, Reuse reuse, std::string option = "--out");
  ~RunDirectory();  ///< releases the lock (the hidden lock file stays: it counts as no content)
  RunDirectory(const RunDirectory&) = delete;
  RunDirectory& operator=(const RunDirectory&) = delete;

  const std::string& path() const { return path_; }
  /// The files removed from an earlier run (ReplaceOurs).
  const std::vector<std::string>& removed() const { return removed_; }

  /// Names a spheres run writes into its folders (sphereN_testT_K.csv, sphereN[.truth].rawlog,
  /// summary.json and its .tmp, plots/*.png): what ReplaceOurs removes, and nothing else.
  static bool is_run_output(const std::string& file_name);
  static constexpr const char* kLockName = ".spheres-run.lock";

 private:
  std::string path_;
  int lock_fd_ = -1;
  std::vector<std::string> removed_;
};

}  // namespace spheres::util
