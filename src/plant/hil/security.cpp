#include "spheres/hil/security.hpp"

#include <sys/stat.h>

#include <filesystem>
#include <stdexcept>

namespace spheres::hil {
namespace {

std::string absolute(const std::string& p) {
  std::error_code ec;
  const auto a = std::filesystem::absolute(p, ec);
  return ec ? p : a.lexically_normal().string();
}

[[noreturn]] void refuse(const SecurityOptions& o, const std::string& what) {
  throw std::invalid_argument("spheres::hil: security set " + o.dir + ": " + what);
}

}  // namespace

std::string sphere_identity(int sphere) { return "s" + std::to_string(sphere); }

SecurityFiles security_files(const SecurityOptions& o) {
  const std::string dir = absolute(o.dir), id = dir + "/" + o.identity;
  // One CA signs identities and permissions (sphere_security); Fast DDS takes them separately.
  return {dir + "/ca.pem", id + "/cert.pem", id + "/key.pem", dir + "/governance.p7s", dir + "/ca.pem",
          id + "/permissions.p7s"};
}

void check_security_files(const SecurityOptions& o) {
  if (o.identity.empty() || o.identity.find('/') != std::string::npos || o.identity[0] == '.')
    refuse(o, "identity \"" + o.identity + "\" is not a name");
  struct stat dir_st {};
  if (stat(o.dir.c_str(), &dir_st) != 0 || !S_ISDIR(dir_st.st_mode))
    refuse(o, "no such directory (make one with: sphere_security " + o.dir + ")");
  const SecurityFiles f = security_files(o);
  for (const std::string* p : {&f.identity_ca, &f.governance, &f.certificate, &f.private_key, &f.permissions}) {
    struct stat st {};
    if (stat(p->c_str(), &st) != 0 || !S_ISREG(st.st_mode))
      refuse(o, "missing " + *p + (p == &f.certificate ? " (no identity \"" + o.identity + "\" in this set)" : ""));
  }
  struct stat key {};
  stat(f.private_key.c_str(), &key);
  // As ssh does with its keys: a private key others can read is no longer private.
  if ((key.st_mode & (S_IRWXG | S_IRWXO)) != 0)
    refuse(o, f.private_key + " is readable by group or others (chmod 600 it)");
}

std::vector<std::pair<std::string, std::string>> security_properties(const SecurityOptions& o) {
  check_security_files(o);
  const SecurityFiles f = security_files(o);
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.", access = "dds.sec.access.builtin.Access-Permissions.";
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {auth + "identity_ca", "file://" + f.identity_ca},
      {auth + "identity_certificate", "file://" + f.certificate},
      {auth + "private_key", "file://" + f.private_key},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {access + "permissions_ca", "file://" + f.permissions_ca},
      {access + "governance", "file://" + f.governance},
      {access + "permissions", "file://" + f.permissions},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

}  // namespace spheres::hil
