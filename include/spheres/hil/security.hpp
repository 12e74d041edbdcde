// DDS Security for the HIL wires: the participant properties that turn on
// Fast DDS 2.9's builtin plugins (OMG DDS Security 1.1) — PKI-DH authentication,
// Access-Permissions access control, AES-GCM-GMAC cryptography — from a set of files made by
// `sphere_security DIR` (apps/sphere_security/sphere_security, which says what each identity may
// publish and subscribe).
//
// A set: DIR/ca.pem (the CA of identities and of permissions), DIR/governance.p7s, and per
// identity DIR/<identity>/{cert.pem, key.pem, permissions.p7s}. Identities: plant, s1..s3,
// ground, monitor.
//
// Cost: a secured endpoint never uses data sharing (Fast DDS turns it off for protected topics),
// every sample is encrypted, and discovery adds a handshake per pair of participants; the
// figures are in src/plant/hil/README.md ("DDS Security").
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace spheres::hil {

struct SecurityOptions {
  std::string dir;       ///< the set made by sphere_security; empty: no security
  std::string identity;  ///< this participant's identity in it: "plant", "s1".."s3", "ground", "monitor"
  bool enabled() const { return !dir.empty(); }
};

/// The identity of each HIL program: "plant", "s<N>" for sphere N (1..3), "ground".
std::string sphere_identity(int sphere);

/// The files of `options` a participant reads, in the order Fast DDS wants them.
struct SecurityFiles {
  std::string identity_ca, certificate, private_key, governance, permissions_ca, permissions;
};
SecurityFiles security_files(const SecurityOptions& options);

/// Checks the set before Fast DDS reads it (Fast DDS would only log and fail to create the
/// participant): every file exists and is a regular file, and the private key is readable by its
/// owner only. Throws std::invalid_argument naming the file and what to do.
void check_security_files(const SecurityOptions& options);

/// The dds.sec.* properties of a secured participant (checks the files first).
std::vector<std::pair<std::string, std::string>> security_properties(const SecurityOptions& options);

}  // namespace spheres::hil
