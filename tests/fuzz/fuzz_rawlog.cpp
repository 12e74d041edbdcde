// libFuzzer target: a raw session log file (spheres-rawlog/1, src/core/RAWLOG.md) through the
// checking reader record::read_rawlog, then record::to_frame of every ToF record it returns (the
// reader's range checks are what keep to_frame's indexing in bounds).
//
// Input byte 0, bit 0 set: before reading, the header CRC and every record CRC that the length
// fields locate are recomputed, so that mutations reach the field checks behind the checksums;
// clear: the bytes go to the reader as they are (the CRC and framing checks themselves). The
// reader takes a path: the file is a memfd (no file system, nothing left behind), read through
// /proc/self/fd. Documented failure: record::RawLogError; anything else is a finding.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "spheres/record/rawlog.hpp"

namespace {

void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint32_t get_le(const std::vector<std::uint8_t>& b, std::size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | b[at + static_cast<std::size_t>(i)];
  return v;
}

// Header CRC at 12 + H, then per record: u16 type, u16 L, u32 CRC of the L payload bytes.
void fix_crcs(std::vector<std::uint8_t>& b) {
  if (b.size() < 12) return;
  const std::size_t h = get_le(b, 8, 4);
  if (h > b.size() || b.size() - h < 16) return;
  put_u32(b, 12 + h, spheres::record::crc32(b.data() + 12, h));
  std::size_t at = 16 + h;
  while (b.size() - at >= 8) {
    const std::size_t len = get_le(b, at + 2, 2);
    if (b.size() - at - 8 < len) return;
    put_u32(b, at + 4, spheres::record::crc32(b.data() + at + 8, len));
    at += 8 + len;
  }
}

int log_file() {
  static const int fd = [] {
    const int f = memfd_create("fuzz_rawlog", 0);
    if (f < 0) std::abort();
    return f;
  }();
  return fd;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  std::vector<std::uint8_t> bytes(data + 1, data + size);
  if ((data[0] & 1U) != 0U) fix_crcs(bytes);
  const int fd = log_file();
  if (ftruncate(fd, 0) != 0 || pwrite(fd, bytes.data(), bytes.size(), 0) != static_cast<ssize_t>(bytes.size()))
    std::abort();
  try {
    const spheres::record::RawLog log = spheres::record::read_rawlog("/proc/self/fd/" + std::to_string(fd));
    for (const spheres::record::TofRecord& r : log.tof) (void)spheres::record::to_frame(r);
  } catch (const spheres::record::RawLogError&) {
  }
  return 0;
}
