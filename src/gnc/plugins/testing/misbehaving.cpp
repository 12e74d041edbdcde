// Test fixture: modules that fail in each way a plugin's code can, for the tests of the plugin
// boundary. All are terminators, so a sequence of one of them is valid.
//   fixture_throw_factory            its factory throws an int (not a std::exception)
//   fixture_throw_step {what: std}   its step throws std::runtime_error("fixture step failed")
//   fixture_throw_step {what: other} its step throws a type that is not a std::exception
//   fixture_crash {during: step}     its step writes into a page without access (SIGSEGV)
//   fixture_crash {during: factory}  its factory does
#include <sys/mman.h>

#include <stdexcept>

#include "spheres/sci/plugin.hpp"

namespace {
using namespace spheres::sci;

struct NotStd {};  // thrown to show that any type is caught

// A store into a page mapped without access: a real SIGSEGV the compiler cannot see coming and the
// sanitizers do not take for undefined behaviour (a null store would be UBSan's, not the handler's).
void crash() {
  void* page = mmap(nullptr, 4096, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (page == MAP_FAILED) throw std::runtime_error("fixture_crash: mmap failed");
  *static_cast<volatile int*>(page) = 1;
}

class ThrowFactory final : public TerminatorModule {
 public:
  explicit ThrowFactory(const ParamValues&) { throw 7; }
  void step(TerminatorContext&) override {}
};

class ThrowStep final : public TerminatorModule {
 public:
  explicit ThrowStep(const ParamValues& p) : std_(p.text("what") == "std") {}
  void step(TerminatorContext&) override {
    if (std_) throw std::runtime_error("fixture step failed");
    throw NotStd{};
  }

 private:
  bool std_;
};

class Crash final : public TerminatorModule {
 public:
  explicit Crash(const ParamValues& p) {
    if (p.text("during") == "factory") crash();
  }
  void step(TerminatorContext&) override { crash(); }
};

void register_modules(Registry& r) {
  r.add(module_info<ThrowFactory>("fixture_throw_factory", "its factory throws an int", {}));
  r.add(module_info<ThrowStep>("fixture_throw_step", "its step throws",
                               {ParamDecl::choice("what", {"std", "other"}, "a std::exception or another type")}));
  r.add(module_info<Crash>("fixture_crash", "segfaults on purpose",
                           {ParamDecl::choice("during", {"factory", "step"}, "where it crashes")}));
}
}  // namespace

SPHERES_SCI_PLUGIN(register_modules)
