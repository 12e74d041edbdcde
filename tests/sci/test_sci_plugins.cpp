// Plugins: the example plugin built by CMake, the loader's error cases and the
// lifetime of plugin code.
#include <dlfcn.h>

#include <cmath>

#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

/// Equivalent wrench (body, about the vehicle's CoM) of one period of on-times (Eq. 2.3).
Vec6 applied_wrench(const VehicleModel& v, const std::array<int, 12>& on, double p) {
  ThrusterVector f = ThrusterVector::Zero();
  for (int j = 0; j < 12; ++j) {
    const double u = on[static_cast<std::size_t>(j)] / 1000.0;
    f[j] = u > v.solenoid_delay ? v.thrust * (std::min(u, p) - v.solenoid_delay) / p : 0.0;
  }
  return gnc::effectiveness(v, 1.0, v.center_of_mass) * f;
}

sci::PluginError plugin_error(const std::string& path, sci::Registry& r) {
  sci::PluginLoader loader;
  try {
    loader.load(path, r);
  } catch (const sci::PluginError& e) {
    return e;
  }
  FAIL("expected a PluginError for " << path);
  throw std::logic_error("unreachable");
}

bool library_mapped(const char* path) {
  void* h = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
  if (h) dlclose(h);
  return h != nullptr;
}

}  // namespace

TEST_CASE("the example plugin's mix_com removes the centre-of-mass torque that mix_simple leaves (2.3.3)",
          "[sci][plugin]") {
  Builtins b;
  sci::PluginLoader loader;
  test::TempFile table("plugin_table.yaml", std::string("format: spheres/1\nname: plugin\nplugins: [") +
                                                SPHERES_EXAMPLE_PLUGIN +
                                                "]\nspheres:\n  - id: 1\n    tests:\n      - test: 1\n        maneuvers:\n"
                                                "          - name: hold\n            sequence:\n"
                                                "              - regulate\n"
                                                "              - control_position_pd: {gain_pos: 1.0, gain_vel: 3.0}\n"
                                                "              - mix_com: {min_pulse_ms: 0}\n"
                                                "              - terminate_elapsed: {time: 1.0}\n");
  const sci::Plan plan = sci::load_table(table.path(), b.registry, loader);
  auto info = b.registry.find("mix_com");
  REQUIRE(info);
  REQUIRE(info->kind == sci::ModuleKind::Mixer);
  REQUIRE(info->library);
  REQUIRE(plan.plugins().size() == 1);
  REQUIRE(loader.loaded().size() == 1);
  REQUIRE(plan.sphere(1)->test(1)->maneuvers[0].modules[2].name == "mix_com");

  VehicleModel v = flight();
  v.center_of_mass = Vec3(0.0, 0.006, 0.012);  // e.g. a half-empty tank off centre
  FakeSphere s;
  s.vehicle = &v;
  auto mix_com = info->factory(sci::make_params(*info, {{"min_pulse_ms", {0}}}));
  auto mix_simple = b.make("mix_simple", {{"min_pulse_ms", {0}}});
  const Vec3 F(0.08, 0.02, -0.03);  // pure force, global = body at the identity attitude
  s.out.control << F.x(), F.y(), F.z(), 0, 0, 0;
  REQUIRE(s.run(*mix_com) == sci::kWriteOnTimes);
  const Vec6 w_com = applied_wrench(v, s.out.on_times_ms, 0.1);
  s.run(*mix_simple);
  const Vec6 w_simple = applied_wrench(v, s.out.on_times_ms, 0.1);
  INFO("mix_com torque " << w_com.tail<3>().transpose() << ", mix_simple torque " << w_simple.tail<3>().transpose());
  REQUIRE((w_com.head<3>() - F).norm() < 2e-3);     // the force, to the 1 ms on-time resolution
  REQUIRE((w_simple.head<3>() - F).norm() < 2e-3);
  REQUIRE(w_com.tail<3>().norm() < 1.5e-4);          // no parasitic torque ...
  const Vec3 parasitic = (-v.center_of_mass).cross(F);  // ... while M about the origin gives −c × F
  REQUIRE(parasitic.norm() > 1e-3);
  REQUIRE((w_simple.tail<3>() - parasitic).norm() < 1.5e-4);

  // Saturation keeps the commanded direction (mix_simple clips each thruster on its own).
  v.center_of_mass = Vec3::Zero();
  const Vec3 big(0.6, 0.3, 0.0);
  s.out.control << big.x(), big.y(), big.z(), 0, 0, 0;
  s.run(*mix_com);
  const Vec3 f_com = applied_wrench(v, s.out.on_times_ms, 0.1).head<3>();
  s.run(*mix_simple);
  const Vec3 f_simple = applied_wrench(v, s.out.on_times_ms, 0.1).head<3>();
  const auto angle = [](const Vec3& a, const Vec3& c) { return std::acos(std::min(1.0, a.normalized().dot(c.normalized()))); };
  REQUIRE(angle(f_com, big) < 1.0 * kPi / 180.0);
  REQUIRE(angle(f_simple, big) > 10.0 * kPi / 180.0);
  REQUIRE(f_com.x() == Approx(2 * v.thrust * 0.95).epsilon(0.02));  // the busiest pair at full on-time
}

TEST_CASE("plugin loader errors: not found, not a library, no entry, ABI mismatch, failed registration",
          "[sci][plugin]") {
  Builtins b;
  const std::size_t builtins = b.registry.size();
  {
    const auto e = plugin_error("/nonexistent/libnothing.so", b.registry);
    REQUIRE(e.code() == sci::PluginError::Code::NotFound);
    REQUIRE(std::string(e.what()) == "plugin '/nonexistent/libnothing.so': no such file");
  }
  {
    test::TempFile fake("not_a_library.so", "this is text, not an ELF file\n");
    const auto e = plugin_error(fake.path(), b.registry);
    REQUIRE(e.code() == sci::PluginError::Code::NotLoadable);
    REQUIRE(std::string(e.what()).find("cannot load") != std::string::npos);
  }
  {
    const auto e = plugin_error(SPHERES_TEST_PLUGIN_NO_ENTRY, b.registry);
    REQUIRE(e.code() == sci::PluginError::Code::MissingEntry);
    REQUIRE(std::string(e.what()).find("does not export spheres_register_modules") != std::string::npos);
  }
  {
    const auto e = plugin_error(SPHERES_TEST_PLUGIN_ABI, b.registry);
    REQUIRE(e.code() == sci::PluginError::Code::AbiMismatch);
    REQUIRE(std::string(e.what()).find("built for SCI ABI version 999, this program has version 2") != std::string::npos);
  }
  {
    // Registers one good module, then clashes with mix_simple: all or nothing.
    const auto e = plugin_error(SPHERES_TEST_PLUGIN_FAILING, b.registry);
    REQUIRE(e.code() == sci::PluginError::Code::RegistrationFailed);
    REQUIRE(std::string(e.what()).find("module 'mix_simple': already registered (built-in)") != std::string::npos);
    REQUIRE_FALSE(b.registry.find("fixture_good_module"));
  }
  REQUIRE(b.registry.size() == builtins);
  REQUIRE(b.registry.find("mix_simple")->origin == "built-in");
}

TEST_CASE("plugin code stays loaded while anything made from it exists, loading twice is harmless", "[sci][plugin]") {
  REQUIRE_FALSE(library_mapped(SPHERES_EXAMPLE_PLUGIN));
  sci::ModuleInstance survivor;
  {
    sci::PluginLoader loader;
    sci::Registry registry;
    sci::register_builtin_modules(registry);
    loader.load(SPHERES_EXAMPLE_PLUGIN, registry);
    const std::size_t n = registry.size();
    loader.load(SPHERES_EXAMPLE_PLUGIN, registry);  // same registry: nothing new
    REQUIRE(registry.size() == n);
    sci::Registry other;
    loader.load(SPHERES_EXAMPLE_PLUGIN, other);  // another registry gets its own entries
    REQUIRE(other.find("mix_com"));
    REQUIRE(loader.loaded().size() == 1);
    auto info = registry.find("mix_com");
    survivor = sci::instantiate(info, sci::make_params(*info, {{"min_pulse_ms", {10}}}));
    REQUIRE(library_mapped(SPHERES_EXAMPLE_PLUGIN));
  }
  // Loader and registries are gone; the instance still runs plugin code.
  REQUIRE(library_mapped(SPHERES_EXAMPLE_PLUGIN));
  FakeSphere s;
  s.out.control << 0.05, 0, 0, 0, 0, 0;
  survivor->reset();
  s.run(*survivor);
  REQUIRE(s.out.on_times_ms[0] == 31);  // same as mix_simple for a pure force at the centre
  REQUIRE(s.out.on_times_ms[1] == 31);
  survivor = {};
  REQUIRE_FALSE(library_mapped(SPHERES_EXAMPLE_PLUGIN));  // the last user closed it
}
