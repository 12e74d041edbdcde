// Test fixture: a plugin whose registration fails half way — it adds one good module, then one
// whose name a built-in already has. The loader must register neither.
#include "spheres/sci/plugin.hpp"

namespace {
using namespace spheres::sci;

class Nothing final : public TerminatorModule {
 public:
  explicit Nothing(const ParamValues&) {}
  void step(TerminatorContext&) override {}
};

void register_modules(Registry& r) {
  r.add(module_info<Nothing>("fixture_good_module", "never terminates", {}));
  r.add(module_info<Nothing>("mix_simple", "clashes with the built-in", {}));
}
}  // namespace

SPHERES_SCI_PLUGIN(register_modules)
