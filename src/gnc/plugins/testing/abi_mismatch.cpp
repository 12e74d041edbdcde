// Test fixture: a plugin compiled against another SCI ABI version (SPHERES_SCI_ABI_VERSION=999 is
// set by CMake), as if built with older or newer headers. Its entry must refuse to register.
#include "spheres/sci/plugin.hpp"

namespace {
void register_modules(spheres::sci::Registry&) {}
}  // namespace

SPHERES_SCI_PLUGIN(register_modules)
