// Test fixture: a plugin with a library constructor that creates the file named by the
// environment variable SPHERES_TEST_CONSTRUCTOR_MARKER — visible proof that its code ran when it
// was loaded. `sphere_sim validate` must not run it; `sphere_sim validate --load-plugins` does.
// Registers one module, fixture_marker (a terminator that never terminates).
#include <cstdio>
#include <cstdlib>

#include "spheres/sci/plugin.hpp"

namespace {
using namespace spheres::sci;

__attribute__((constructor)) void mark_loaded() {
  const char* path = std::getenv("SPHERES_TEST_CONSTRUCTOR_MARKER");
  if (path == nullptr || *path == '\0') return;
  if (std::FILE* f = std::fopen(path, "w")) {
    std::fputs("the plugin's constructor ran\n", f);
    std::fclose(f);
  }
}

class Marker final : public TerminatorModule {
 public:
  explicit Marker(const ParamValues&) {}
  void step(TerminatorContext&) override {}
};

void register_modules(Registry& r) { r.add(module_info<Marker>("fixture_marker", "never terminates", {})); }
}  // namespace

SPHERES_SCI_PLUGIN(register_modules)
