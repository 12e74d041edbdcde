// The keys a maneuver table may have: its top level and each sphere entry. One list for every
// loader that reads a table (the SCI table loader, the plant's scenario reader): each checks its
// own keys and lets the others' through, so a key misspelt anywhere is refused by both alike.
#pragma once

#include <string>
#include <vector>

namespace spheres::config {

const std::vector<std::string>& table_keys();         ///< top level
const std::vector<std::string>& table_sphere_keys();  ///< an entry of `spheres:`

}  // namespace spheres::config
