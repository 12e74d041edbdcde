// Checking a plugin file without loading it: a small ELF64 reader (<elf.h> structures) that finds
// the entry function in the dynamic symbol table, the table dlsym would search. The file is read
// into memory and every header, section and string is bounds-checked before it is looked at;
// structures are copied out with memcpy, so nothing depends on the file's alignment.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <elf.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "spheres/sci/plugin.hpp"
#include "spheres/sci/plugin_policy.hpp"

namespace spheres::sci {
namespace {

constexpr std::uint64_t kMaxPluginBytes = 1ULL << 30;  // a plugin is a few MB; refuse absurd files

#if defined(__x86_64__)
constexpr int kHostMachine = EM_X86_64;
#elif defined(__aarch64__)
constexpr int kHostMachine = EM_AARCH64;
#else
constexpr int kHostMachine = -1;  // unknown here: the machine is not checked
#endif

[[noreturn]] void not_loadable(const std::string& path, const std::string& why) {
  throw PluginError(PluginError::Code::NotLoadable, "plugin '" + path + "': " + why);
}

std::vector<unsigned char> read_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) not_loadable(path, std::string("cannot read: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || st.st_size < 0 || static_cast<std::uint64_t>(st.st_size) > kMaxPluginBytes) {
    ::close(fd);
    not_loadable(path, "cannot read: not a plausible size for a shared library");
  }
  std::vector<unsigned char> bytes(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = ::read(fd, bytes.data() + got, bytes.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (got != bytes.size()) not_loadable(path, "cannot read the whole file");
  return bytes;
}

/// [offset, offset + size) lies in a file of `file_size` bytes (no overflow).
bool in_file(std::uint64_t offset, std::uint64_t size, std::size_t file_size) {
  return offset <= file_size && size <= file_size - offset;
}

template <class T>
T read_at(const std::vector<unsigned char>& bytes, std::uint64_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));  // caller checked in_file(offset, sizeof(T))
  return value;
}

}  // namespace

void inspect_plugin_file(const std::string& path) {
  const std::vector<unsigned char> b = read_file(path);
  const std::string not_elf = "not an ELF shared object (cannot load it)";
  if (!in_file(0, sizeof(Elf64_Ehdr), b.size()) || std::memcmp(b.data(), ELFMAG, SELFMAG) != 0)
    not_loadable(path, not_elf + ": no ELF header");
  const auto eh = read_at<Elf64_Ehdr>(b, 0);
  if (eh.e_ident[EI_CLASS] != ELFCLASS64) not_loadable(path, not_elf + ": not a 64-bit ELF file");
  const unsigned char host_data = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__ ? ELFDATA2LSB : ELFDATA2MSB;
  if (eh.e_ident[EI_DATA] != host_data) not_loadable(path, not_elf + ": built for the other byte order");
  if (eh.e_type != ET_DYN) not_loadable(path, not_elf + ": ELF type " + std::to_string(eh.e_type) + ", not a shared object");
  if (kHostMachine >= 0 && eh.e_machine != kHostMachine)
    not_loadable(path, not_elf + ": built for another machine (ELF machine " + std::to_string(eh.e_machine) + ")");
  if (eh.e_shnum == 0 || eh.e_shentsize != sizeof(Elf64_Shdr) ||
      !in_file(eh.e_shoff, static_cast<std::uint64_t>(eh.e_shnum) * sizeof(Elf64_Shdr), b.size()))
    not_loadable(path, not_elf + ": no readable section headers");

  auto section = [&](std::uint64_t i) { return read_at<Elf64_Shdr>(b, eh.e_shoff + i * sizeof(Elf64_Shdr)); };
  bool have_dynsym = false;
  for (std::uint64_t i = 0; i < eh.e_shnum; ++i) {
    const Elf64_Shdr sym = section(i);
    if (sym.sh_type != SHT_DYNSYM) continue;
    have_dynsym = true;
    if (sym.sh_entsize != sizeof(Elf64_Sym) || !in_file(sym.sh_offset, sym.sh_size, b.size()) ||
        sym.sh_link >= eh.e_shnum)
      not_loadable(path, not_elf + ": malformed dynamic symbol table");
    const Elf64_Shdr str = section(sym.sh_link);
    if (str.sh_type != SHT_STRTAB || !in_file(str.sh_offset, str.sh_size, b.size()))
      not_loadable(path, not_elf + ": malformed dynamic string table");
    const std::size_t name_len = std::strlen(kPluginEntrySymbol);
    for (std::uint64_t k = 0; k < sym.sh_size / sizeof(Elf64_Sym); ++k) {
      const auto s = read_at<Elf64_Sym>(b, sym.sh_offset + k * sizeof(Elf64_Sym));
      // The name, with its terminating NUL, must lie inside the string table.
      if (s.st_name >= str.sh_size || str.sh_size - s.st_name < name_len + 1) continue;
      const unsigned char* name = b.data() + str.sh_offset + s.st_name;
      if (std::memcmp(name, kPluginEntrySymbol, name_len + 1) != 0) continue;
      const unsigned bind = ELF64_ST_BIND(s.st_info), type = ELF64_ST_TYPE(s.st_info);
      const unsigned visibility = ELF64_ST_VISIBILITY(s.st_other);
      if (s.st_shndx != SHN_UNDEF && type == STT_FUNC && (bind == STB_GLOBAL || bind == STB_WEAK) &&
          (visibility == STV_DEFAULT || visibility == STV_PROTECTED))
        return;  // defined, exported function: what dlsym would find
    }
  }
  if (!have_dynsym) not_loadable(path, not_elf + ": no dynamic symbol table");
  throw PluginError(PluginError::Code::MissingEntry, "plugin '" + path + "': does not export " +
                                                         std::string(kPluginEntrySymbol) +
                                                         " (define it with SPHERES_SCI_PLUGIN)");
}

}  // namespace spheres::sci
