// Stale Fast DDS segments in /dev/shm: a process killed hard (SIGKILL, a crash)
// leaves its shared-memory transport segments and data-sharing pools behind; a clean exit removes
// them (participant.hpp). HIL processes call this at start.
//   - a segment with a lock file (<name>_el: one owner holds an exclusive flock; <name>_sl: its
//     users hold shared flocks) is stale when the lock can be taken: nobody holds it. The segment,
//     its lock file and its semaphore (sem.<name>_mutex) go;
//   - any other Fast DDS file (data-sharing pools fast_datasharing_* have no lock; a port segment
//     may have lost its lock file) is stale when no process maps or holds it (/proc/*/maps,
//     /proc/*/fd: a live participant maps every segment and semaphore it uses) and it is older
//     than a few seconds (a file being created right now is not mapped yet).
// Only Fast DDS's own file names are touched, and none younger than a few seconds (a process
// starting at the same moment may not hold its locks or map its segments yet).
#pragma once

#include <string>
#include <vector>

namespace spheres::hilnode {

struct ShmCleanup {
  std::vector<std::string> removed;  ///< file names removed from /dev/shm
};

/// Removes the stale Fast DDS files in `dir` (default /dev/shm).
ShmCleanup clean_stale_shm(const std::string& dir = "/dev/shm", double min_age_s = 5.0);

}  // namespace spheres::hilnode
