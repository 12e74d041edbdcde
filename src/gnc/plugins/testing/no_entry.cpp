// Test fixture: a shared library that is not an SCI plugin (no spheres_register_modules).
extern "C" __attribute__((visibility("default"))) int spheres_not_a_plugin(int x) { return x + 1; }
