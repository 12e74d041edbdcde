// Test fixture: a plugin whose entry point is written by hand (SPHERES_SCI_PLUGIN would catch
// everything itself) and throws: an int when SPHERES_TEST_THROW_STD is 0, a std::runtime_error
// otherwise. The loader must turn either into a located error instead of aborting the program.
#include <stdexcept>

#include "spheres/sci/plugin.hpp"

extern "C" __attribute__((visibility("default"))) int spheres_register_modules(spheres::sci::Registry*, int) {
#if SPHERES_TEST_THROW_STD
  throw std::runtime_error("the fixture's entry point gave up");
#else
  throw 42;  // not a std::exception
#endif
}
