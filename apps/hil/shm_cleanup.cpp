#include "shm_cleanup.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <ctime>
#include <fstream>
#include <set>

namespace spheres::hilnode {
namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

std::vector<std::string> list(const std::string& dir) {
  std::vector<std::string> out;
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d)) {
      const std::string n = e->d_name;
      if (n.rfind("fastrtps_", 0) == 0 || n.rfind("sem.fastrtps_", 0) == 0 || n.rfind("fast_datasharing_", 0) == 0)
        out.push_back(n);
    }
    closedir(d);
  }
  return out;
}

/// Whether nobody holds a flock on `path` (we could take it exclusively, and then let it go).
bool lock_free(const std::string& path) {
  const int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;
  const bool free = flock(fd, LOCK_EX | LOCK_NB) == 0;
  if (free) flock(fd, LOCK_UN);
  close(fd);
  return free;
}

/// Every path under `dir` some process maps or holds open.
std::set<std::string> in_use(const std::string& dir) {
  std::set<std::string> out;
  DIR* proc = opendir("/proc");
  if (!proc) return out;
  while (dirent* e = readdir(proc)) {
    if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
    const std::string base = std::string("/proc/") + e->d_name;
    std::ifstream maps(base + "/maps");
    for (std::string line; std::getline(maps, line);) {
      const auto at = line.find(dir + "/");
      if (at != std::string::npos) out.insert(line.substr(at));
    }
    if (DIR* fds = opendir((base + "/fd").c_str())) {
      while (dirent* f = readdir(fds)) {
        char target[512] = {};
        const std::string link = base + "/fd/" + f->d_name;
        if (readlink(link.c_str(), target, sizeof target - 1) > 0 && std::string(target).rfind(dir + "/", 0) == 0)
          out.insert(target);
      }
      closedir(fds);
    }
  }
  closedir(proc);
  return out;
}

}  // namespace

ShmCleanup clean_stale_shm(const std::string& dir, double min_age_s) {
  ShmCleanup r;
  const std::vector<std::string> names = list(dir);
  const std::set<std::string> present(names.begin(), names.end());
  auto remove = [&](const std::string& n) {
    if (present.count(n) && unlink((dir + "/" + n).c_str()) == 0) r.removed.push_back(n);
  };
  const std::time_t now = std::time(nullptr);
  // Files younger than min_age_s are never touched: a process starting right now may not hold
  // its locks or map its segments yet.
  auto young = [&](const std::string& n) {
    struct stat st {};
    return stat((dir + "/" + n).c_str(), &st) != 0 || static_cast<double>(now - st.st_mtime) < min_age_s;
  };
  for (const std::string& n : names) {
    if (!ends_with(n, "_el") && !ends_with(n, "_sl")) continue;
    const std::string segment = n.substr(0, n.size() - 3);
    if (young(n) || young(segment) || !lock_free(dir + "/" + n)) continue;
    remove(segment);
    remove(n);
    remove("sem." + segment + "_mutex");
  }
  const std::set<std::string> used = in_use(dir);
  for (const std::string& n : names) {
    const std::string path = dir + "/" + n;
    if (young(n) || used.count(path)) continue;
    remove(n);
  }
  return r;
}

}  // namespace spheres::hilnode
