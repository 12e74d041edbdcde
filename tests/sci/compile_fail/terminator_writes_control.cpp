// Must NOT compile (CTest sci_context_rejects_forbidden_write): a terminator's context has no
// right to the control array (4.3.5), so set_force fails its static_assert.
#include "spheres/sci/module.hpp"

namespace {
class Rogue final : public spheres::sci::TerminatorModule {
 public:
  void step(spheres::sci::TerminatorContext& c) override { c.set_force(spheres::Vec3::Zero()); }
};
}  // namespace

int main() {
  Rogue r;
  return static_cast<int>(r.kind());
}
