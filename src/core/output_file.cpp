#include "spheres/util/output_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace spheres::util {
namespace {

std::string reason(int err) {
  if (err == EEXIST) return "it already exists (a file or a symlink; this run writes only new files)";
  if (err == ELOOP) return "it is a symlink (output is never written through one)";
  return std::strerror(err);
}

// A stdio stream on a new descriptor, or null with errno set. Read access too: a sink that hits
// a full disk reads its tail back to cut a half-written row.
std::FILE* open_stream(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC | flags, 0644);
  if (fd < 0) return nullptr;
  std::FILE* f = ::fdopen(fd, "w");
  if (!f) {
    const int err = errno;
    ::close(fd);
    errno = err;
  }
  return f;
}

std::FILE* open_or_throw(const std::string& path, int flags) {
  std::FILE* f = open_stream(path, flags);
  if (!f) {
    const int err = errno;
    throw std::runtime_error("cannot create " + path + ": " + reason(err));
  }
  return f;
}

}  // namespace

std::FILE* create_new_file(const std::string& path) { return open_or_throw(path, O_EXCL); }
std::FILE* open_replacing(const std::string& path) { return open_or_throw(path, O_TRUNC); }

void write_file_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  ::unlink(tmp.c_str());  // left by a run killed while writing it (unlink never follows a symlink)
  std::FILE* f = open_stream(tmp, O_EXCL);
  if (!f) {  // named as the caller's file, not the scratch one
    const int err = errno;
    throw std::runtime_error("cannot write " + path + ": " + reason(err));
  }
  errno = 0;
  const bool wrote = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0;
  const int write_err = errno;
  const bool closed = std::fclose(f) == 0;
  const int close_err = errno;
  if (!wrote || !closed) {
    ::unlink(tmp.c_str());
    const int err = !wrote ? write_err : close_err;
    throw std::runtime_error("cannot write " + path + ": " + (err ? std::strerror(err) : "I/O error"));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot write " + path + ": " + std::strerror(err));
  }
}

}  // namespace spheres::util
