// What the HIL wire tests look at outside Fast DDS: files in /dev/shm, this process's sockets, the
// scheduling policy of its threads. Linux only (as the project).
#pragma once

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace spheres::test {

/// Names in /dev/shm that Fast DDS makes: SHM transport segments and ports (fastrtps_*, and their
/// semaphores sem.fastrtps_*), data-sharing pools (fast_datasharing_*).
inline std::set<std::string> fastdds_shm_files() {
  std::set<std::string> out;
  if (DIR* d = opendir("/dev/shm")) {
    while (dirent* e = readdir(d)) {
      const std::string n = e->d_name;
      if (n.find("fastrtps") != std::string::npos || n.find("fast_datasharing") != std::string::npos ||
          n.find("fastdds") != std::string::npos)
        out.insert(n);
    }
    closedir(d);
  }
  return out;
}

/// Whether this process has /dev/shm/<name> open or mapped.
inline bool held_by_this_process(const std::string& name) {
  const std::string path = "/dev/shm/" + name;
  std::ifstream maps("/proc/self/maps");
  for (std::string line; std::getline(maps, line);)
    if (line.size() >= path.size() && line.compare(line.size() - path.size(), path.size(), path) == 0) return true;
  bool held = false;
  if (DIR* fds = opendir("/proc/self/fd")) {
    while (dirent* e = readdir(fds)) {
      char target[512] = {};
      const std::string link = std::string("/proc/self/fd/") + e->d_name;
      if (readlink(link.c_str(), target, sizeof target - 1) > 0 && path == target) {
        held = true;
        break;
      }
    }
    closedir(fds);
  }
  return held;
}

/// The /dev/shm files some live process (any this user can inspect) has open or mapped.
inline std::set<std::string> shm_files_in_use() {
  std::set<std::string> out;
  const std::string prefix = "/dev/shm/";
  DIR* proc = opendir("/proc");
  if (!proc) return out;
  while (dirent* p = readdir(proc)) {
    if (!std::isdigit(static_cast<unsigned char>(p->d_name[0]))) continue;
    const std::string base = std::string("/proc/") + p->d_name;
    std::ifstream maps(base + "/maps");
    for (std::string line; std::getline(maps, line);) {
      const auto at = line.find(prefix);
      if (at != std::string::npos) out.insert(line.substr(at + prefix.size()));
    }
    if (DIR* fds = opendir((base + "/fd").c_str())) {
      while (dirent* e = readdir(fds)) {
        char target[512] = {};
        const std::string link = base + "/fd/" + e->d_name;
        const std::string t = readlink(link.c_str(), target, sizeof target - 1) > 0 ? target : "";
        if (t.compare(0, prefix.size(), prefix) == 0) out.insert(t.substr(prefix.size()));
      }
      closedir(fds);
    }
  }
  closedir(proc);
  return out;
}

/// Fast DDS files in /dev/shm that were not there at `before` and that no live process holds: what
/// a finished session left behind. Files a concurrent session (another test, a user's run) holds
/// are alive, not left behind, so the check stays true under ctest -j.
inline std::set<std::string> left_behind_since(const std::set<std::string>& before) {
  const auto in_use = shm_files_in_use();
  std::set<std::string> out;
  for (const auto& n : fastdds_shm_files())
    if (!before.count(n) && !in_use.count(n)) out.insert(n);
  return out;
}

/// The DDS domain of a shared-memory port file (fastrtps_port<N>..., sem.fastrtps_port<N>_mutex):
/// Fast DDS's port N = 7400 + 250 domain + offset (offset < 250); -1 for other files.
inline int port_file_domain(const std::string& name) {
  const auto at = name.find("port");
  if (at == std::string::npos) return -1;
  int port = 0;
  std::size_t i = at + 4;
  if (i >= name.size() || !std::isdigit(static_cast<unsigned char>(name[i]))) return -1;
  while (i < name.size() && std::isdigit(static_cast<unsigned char>(name[i]))) port = port * 10 + (name[i++] - '0');
  return port >= 7400 ? (port - 7400) / 250 : -1;
}

/// Which Fast DDS files in /dev/shm are this test's: those this process held while its entities
/// lived (note()), and the port files of its domain. Other files may belong to tests running at
/// the same time (ctest -j) and are not looked at.
class ShmWatch {
 public:
  explicit ShmWatch(int domain) : domain_(domain) {}
  void note() {
    for (const auto& n : fastdds_shm_files())
      if (held_by_this_process(n)) seen_.insert(n);
  }
  const std::set<std::string>& seen() const { return seen_; }
  /// This test's files still in /dev/shm (call after deleting every entity): none expected.
  std::set<std::string> left() const {
    std::set<std::string> out;
    for (const auto& n : fastdds_shm_files())
      if (seen_.count(n) || port_file_domain(n) == domain_ || held_by_this_process(n)) out.insert(n);
    return out;
  }

 private:
  int domain_;
  std::set<std::string> seen_;
};

/// Socket inodes this process holds open.
inline std::set<unsigned long> own_socket_inodes() {
  std::set<unsigned long> out;
  if (DIR* d = opendir("/proc/self/fd")) {
    while (dirent* e = readdir(d)) {
      char target[256] = {};
      const std::string path = std::string("/proc/self/fd/") + e->d_name;
      const ssize_t n = readlink(path.c_str(), target, sizeof target - 1);
      if (n <= 0) continue;
      unsigned long inode = 0;
      if (std::sscanf(target, "socket:[%lu]", &inode) == 1) out.insert(inode);
    }
    closedir(d);
  }
  return out;
}

struct SocketEntry {
  std::string local;  ///< "0100007F:1CE8" as /proc/net/udp writes it (address hex, port hex)
  std::string remote;
};

/// This process's sockets listed in /proc/net/<table> (udp, udp6, tcp, tcp6).
inline std::vector<SocketEntry> own_sockets(const std::string& table) {
  const auto inodes = own_socket_inodes();
  std::vector<SocketEntry> out;
  std::ifstream f("/proc/net/" + table);
  std::string line;
  std::getline(f, line);  // header
  while (std::getline(f, line)) {
    std::istringstream s(line);
    std::string slot, local, remote, st, queues, timer, retr, uid, timeout;
    unsigned long inode = 0;
    s >> slot >> local >> remote >> st >> queues >> timer >> retr >> uid >> timeout >> inode;
    if (inodes.count(inode)) out.push_back({local, remote});
  }
  return out;
}

/// Scheduling policy (0 SCHED_OTHER, 1 SCHED_FIFO, 2 SCHED_RR, ...) of every thread of this process.
inline std::vector<std::pair<int, int>> thread_policies() {
  std::vector<std::pair<int, int>> out;
  if (DIR* d = opendir("/proc/self/task")) {
    while (dirent* e = readdir(d)) {
      if (e->d_name[0] == '.') continue;
      std::ifstream f(std::string("/proc/self/task/") + e->d_name + "/stat");
      std::string stat((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      const auto close = stat.rfind(')');
      if (close == std::string::npos) continue;
      std::istringstream s(stat.substr(close + 2));  // field 3 onwards
      std::string field;
      int policy = -1;
      for (int i = 3; i <= 41 && (s >> field); ++i)
        if (i == 41) policy = std::stoi(field);
      out.emplace_back(std::stoi(e->d_name), policy);
    }
    closedir(d);
  }
  return out;
}

}  // namespace spheres::test
