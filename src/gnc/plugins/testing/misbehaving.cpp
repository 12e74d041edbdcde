// Test fixture: modules that fail in each way a plugin's code can, for the tests of the plugin
// boundary (issue 13 item 5). All are terminators, so a sequence of one of them is valid.
//   fixture_throw_factory            its factory throws an int (not a std::exception)
//   fixture_throw_step {what: std}   its step throws std::runtime_error("fixture step failed")
//   fixture_throw_step {what: other} its step throws a type that is not a std::exception
//   fixture_crash {during: step}     its step writes through a null pointer (SIGSEGV)
//   fixture_crash {during: factory}  its factory does
#include <cstdint>
#include <stdexcept>

#include "spheres/sci/plugin.hpp"

namespace {
using namespace spheres::sci;

struct NotStd {};  // thrown to show that any type is caught

// Read through a volatile so the compiler cannot see the null: a real fault, not a trap.
volatile std::uintptr_t g_bad_address = 0;
void crash() { *reinterpret_cast<volatile int*>(g_bad_address) = 1; }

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
