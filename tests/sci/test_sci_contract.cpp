// The framework's guarantees: validation mode catches broken module contracts (4.3.2–4.3.5),
// every module of a maneuver is reset when it starts (4.3.1), and stepping does not allocate.
#include <atomic>
#include <cstdlib>
#include <new>

#include "../support/alloc_guard.hpp"
#include "sci_fixtures.hpp"

using namespace spheres;
using namespace spheres::test;


namespace {

// --- modules that break their contract -------------------------------------------------------------
class TargetOnly final : public sci::CommandModule {  // forgets find_error (4.3.2 rule 2)
 public:
  explicit TargetOnly(const sci::ParamValues&) {}
  void step(sci::CommandContext& c) override { c.set_target(c.estimate()); }
};
class ErrorOnly final : public sci::CommandModule {  // never writes the target (rule 1)
 public:
  explicit ErrorOnly(const sci::ParamValues&) {}
  void step(sci::CommandContext& c) override { c.find_error(); }
};
class SilentController final : public sci::ControllerModule {  // writes no control (4.3.3)
 public:
  explicit SilentController(const sci::ParamValues&) {}
  void step(sci::ControllerContext&) override {}
};
class SilentMixer final : public sci::MixerModule {  // writes no on-times (4.3.4)
 public:
  explicit SilentMixer(const sci::ParamValues&) {}
  void step(sci::MixerContext&) override {}
};
// A terminator that bypasses its context: const_cast on what it may only read. The context API
// cannot do this (set_force on a TerminatorContext does not compile); the snapshot catches it.
class MeddlingTerminator final : public sci::TerminatorModule {
 public:
  explicit MeddlingTerminator(const sci::ParamValues&) {}
  void step(sci::TerminatorContext& c) override {
    const_cast<Vec6&>(c.control())[0] += 1.0;
    c.terminate();
  }
};
// A multi-type module that declares on-times only but also writes the control array.
class OverreachingMulti final : public sci::MultiTypeModule {
 public:
  explicit OverreachingMulti(const sci::ParamValues&) {}
  void step(sci::MultiTypeContext& c) override {
    c.set_on_time(3, 20);
    c.set_force(Vec3(0.1, 0, 0));
  }
};
// Counts resets and steps, to check the framework's reset guarantee.
struct Counts {
  int resets = 0, steps = 0;
};
class Counting final : public sci::TerminatorModule {
 public:
  Counting(const sci::ParamValues&, Counts* c) : counts_(c) {}
  void reset() override {
    ++counts_->resets;
    reps_ = 0;
  }
  void step(sci::TerminatorContext& c) override {
    ++counts_->steps;
    if (++reps_ >= 2) c.terminate();
  }

 private:
  Counts* counts_;
  int reps_ = 0;
};

template <class M>
void add_rogue(sci::Registry& r, const char* name, unsigned writes = 0) {
  sci::ModuleInfo info = sci::module_info<M>(name, "breaks its contract", {});
  info.writes = writes;
  r.add(std::move(info));
}

std::vector<std::string> rules(const sci::ContractLog& log) {
  std::vector<std::string> out;
  for (const auto& v : log) out.push_back(std::string(v.module) + ": " + v.rule);
  return out;
}

}  // namespace

TEST_CASE("validation mode reports every broken module contract", "[sci][contract]") {
  Builtins b;
  add_rogue<TargetOnly>(b.registry, "rogue_target_only");
  add_rogue<ErrorOnly>(b.registry, "rogue_error_only");
  add_rogue<SilentController>(b.registry, "rogue_silent_controller");
  add_rogue<SilentMixer>(b.registry, "rogue_silent_mixer");
  add_rogue<MeddlingTerminator>(b.registry, "rogue_meddling_terminator");
  add_rogue<OverreachingMulti>(b.registry, "rogue_overreaching_multi", sci::kWriteOnTimes);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"rogue_target_only", "command did not call find_error (4.3.2 rule 2)"},
      {"rogue_error_only", "command did not write the target state (4.3.2 rule 1)"},
      {"rogue_silent_controller", "controller wrote no control (4.3.3 rule 1)"},
      {"rogue_silent_mixer", "mixer wrote no thruster on-times (4.3.4 rule 1)"},
      {"rogue_meddling_terminator", "terminator wrote something other than the termination flag (4.3.5)"},
      {"rogue_overreaching_multi", "wrote the control array, which only a controller may (4.3.3)"},
  };
  for (const auto& [name, rule] : cases) {
    INFO(name);
    auto m = b.maneuver({{name, {}}});
    FakeSphere s;
    sci::ContractLog log;
    m.reset();
    s.run(m, &log);
    REQUIRE(rules(log) == std::vector<std::string>{name + ": " + rule});
    REQUIRE(log[0].module_index == 0);
    REQUIRE(log[0].maneuver == 1);
  }
  // Without a log nothing is checked (flight mode), and the outputs are what the module did.
  auto m = b.maneuver({{"rogue_meddling_terminator", {}}});
  FakeSphere s;
  m.reset();
  s.run(m);
  REQUIRE(s.out.control[0] == 1.0);
}

TEST_CASE("validation mode: the built-in sequences of the reference keep their contracts", "[sci][contract]") {
  Builtins b;
  auto m = b.maneuver({{"regulate", {}},
                       {"control_attitude_nlpd", {{"gain_angle", {0.03}}, {"gain_rate", {0.06}}}},
                       {"control_position_pd", {{"gain_pos", {1.0}}, {"gain_vel", {3.0}}}},
                       {"mix_simple", {{"min_pulse_ms", {15}}}},
                       {"terminate_hold_vel", {{"threshold", {0.01}}, {"hold_time", {2.0}}}},
                       {"delay_termination", {{"delay", {1.0}}}},
                       {"goto_maneuver", {{"maneuver", {1}}}},
                       {"telemetry", {{"to", {2}}}},
                       {"terminate_elapsed", {{"time", {0.5}}}},
                       {"wait_for_all", {{"delay", {0.1}}}}});
  FakeSphere s;
  s.shared.participants = 0b10;
  s.estimate = at(Vec3(1, 1, 1));
  sci::ContractLog log;
  m.reset();
  for (int k = 0; k < 20; ++k) {
    s.estimate.velocity = Vec3(0.05 * (k % 3), 0, 0);
    s.run(m, &log);
    deliver(s, {});
    s.advance();
  }
  INFO(rules(log).size());
  REQUIRE(log.empty());
}

TEST_CASE("the framework resets every module of a maneuver when it starts (4.3.1)", "[sci][contract][runner]") {
  Builtins b;
  Counts first, second;
  for (auto [name, counts] : {std::pair{"counting_first", &first}, std::pair{"counting_second", &second}}) {
    sci::ModuleInfo info;
    info.name = name;
    info.kind = sci::ModuleKind::Terminator;
    info.doc = "counts";
    Counts* c = counts;
    info.factory = [c](const sci::ParamValues& p) { return std::make_unique<Counting>(p, c); };
    b.registry.add(std::move(info));
  }
  test::TempFile table("resets.yaml",
                       "format: spheres/1\nname: resets\nspheres:\n  - id: 1\n    tests:\n      - test: 1\n"
                       "        maneuvers:\n          - {name: a, sequence: [counting_first]}\n"
                       "          - {name: b, sequence: [counting_second, counting_second]}\n");
  sci::PluginLoader loader;
  const sci::Plan plan = sci::load_table(table.path(), b.registry, loader);
  first = second = {};  // the loader instantiated each module once to check it
  sci::ManeuverRunner runner(plan, 1);
  FakeSphere s;
  runner.start(1, 1);
  REQUIRE(first.resets == 1);
  REQUIRE(second.resets == 0);
  runner.step(s.inputs(), s.out);
  runner.step(s.inputs(), s.out);
  REQUIRE(s.out.terminate);  // after two reps
  runner.start(1, runner.next_after(s.out, s.shared));
  REQUIRE(runner.maneuver() == 2);
  REQUIRE(second.resets == 2);  // both instances of maneuver 2
  runner.step(s.inputs(), s.out);
  REQUIRE_FALSE(s.out.terminate);
  REQUIRE(second.steps == 2);
  runner.start(1, 1);  // re-entering maneuver 1 (goto): its state starts over
  REQUIRE(first.resets == 2);
  runner.step(s.inputs(), s.out);
  REQUIRE_FALSE(s.out.terminate);  // one rep, not three: the counter was reset
}

TEST_CASE("stepping maneuvers does not allocate", "[sci][contract][runner]") {
  Builtins b;
  sci::PluginLoader loader;
  const sci::Plan plan = sci::load_table(config_dir() + "/tests/example2_formation.yaml", b.registry, loader);
  sci::ManeuverRunner leader(plan, 1), follower(plan, 2);
  sci::Maneuver keep = sci::make_station_keeping(b.registry);
  sci::Maneuver null_v = sci::make_null_velocity(b.registry);
  FakeSphere s1, s2;
  s1.id = 1;
  s2.id = 2;
  s1.pads_master = s2.pads_master = 1;
  s1.shared.participants = s2.shared.participants = 0b110;
  s1.estimate = at(Vec3(1.4, 1.0, 1.0));
  s2.estimate = at(Vec3(0.6, 1.0, 1.0));
  sci::ContractLog log;
  long allocations = -1;
  for (int maneuver : {1, 2}) {
    leader.start(1, maneuver);
    follower.start(1, maneuver);
    keep.reset();
    null_v.reset();
    spheres::test::AllocGuard guard;
    for (int k = 0; k < 30; ++k) {
      leader.step(s1.inputs(), s1.out);
      follower.step(s2.inputs(), s2.out);
      keep.step(s1.inputs(), s1.out, &log);
      null_v.step(s2.inputs(), s2.out);
      s1.advance();
      s2.advance();
      deliver(s1, {&s2});
      deliver(s2, {&s1});
    }
    allocations = static_cast<long>(guard.allocations());
    REQUIRE(allocations == 0);
  }
  REQUIRE(log.empty());
}
