// Maneuver execution and validation mode (4.3, 4.5, B.3.6).
#include <chrono>
#include <cstring>
#include <stdexcept>

#include "spheres/sci/plugin_boundary.hpp"
#include "spheres/sci/runner.hpp"

namespace spheres::sci {
namespace {

bool same(const State& a, const State& b) {
  const auto x = a.to_array(), y = b.to_array();
  return std::memcmp(x.data(), y.data(), sizeof(double) * x.size()) == 0;
}

bool same(const SciMessage& a, const SciMessage& b) {
  return a.type == b.type && a.to_mask == b.to_mask && a.maneuver == b.maneuver &&
         std::memcmp(&a.test_time, &b.test_time, sizeof(double)) == 0 &&
         std::memcmp(&a.delay, &b.delay, sizeof(double)) == 0 && same(a.state, b.state);
}

/// What changed between two snapshots, as WriteBits.
unsigned changes(const ControlOutputs& before, const ControlOutputs& after) {
  unsigned w = 0;
  if (!same(before.target, after.target)) w |= kWriteTarget;
  if (!same(before.error, after.error)) w |= kWriteError;
  if (std::memcmp(before.control.data(), after.control.data(), sizeof(double) * 6) != 0) w |= kWriteControl;
  if (before.on_times_ms != after.on_times_ms) w |= kWriteOnTimes;
  if (!before.terminate && after.terminate) w |= kWriteTermination;
  if (before.terminate && !after.terminate) w |= kWriteUntermination;
  if (before.next_maneuver != after.next_maneuver || before.consumed_command != after.consumed_command)
    w |= kWriteTermination;
  if (before.control_frequency != after.control_frequency) w |= kWriteFrequency;
  if (before.outbox.size() != after.outbox.size() || before.outbox.dropped() != after.outbox.dropped()) {
    w |= kWriteSend;
  } else {
    for (int i = 0; i < before.outbox.size(); ++i)
      if (!same(before.outbox[i], after.outbox[i])) w |= kWriteSend;
  }
  return w;
}

const char* forbidden_rule(ModuleKind kind, unsigned bad) {
  if (kind == ModuleKind::Terminator) return "terminator wrote something other than the termination flag (4.3.5)";
  if (bad & (kWriteTarget | kWriteError)) return "wrote the target or error, which only a command may (4.3.2)";
  if (bad & kWriteControl) return "wrote the control array, which only a controller may (4.3.3)";
  if (bad & kWriteOnTimes) return "wrote thruster on-times, which only a mixer may (4.3.4)";
  if (bad & kWriteUntermination) return "cleared the termination flag, which only flow control may (4.3.6)";
  if (bad & kWriteTermination) return "wrote the termination flag or next maneuver, which only terminators and flow control may (4.3.5-4.3.6)";
  if (bad & kWriteSend) return "sent a message, which only flow control and data sharing may";
  if (bad & kWriteFrequency) return "changed the control frequency, which only controllers and mixers may";
  return "wrote outside its kind's contract";
}

/// "file:line:col: module 'x' of plugin '/p.so' threw in step: what" (the location only when known).
[[noreturn]] void throw_module_error(const std::string& who, const config::Location& where, const char* phase) {
  const std::string at = where.file.empty() ? "" : where.str() + ": ";
  throw ModuleError(at + who + " threw in " + phase + ": " + current_exception_text());
}

}  // namespace

unsigned step_module(Module& module, const ControlInputs& in, ControlOutputs& out) {
  detail::StepFrame frame{&in, &out, 0};
  module.run(frame);
  return frame.written;
}

Maneuver::Maneuver(int test, const ManeuverPlan& plan) : test_(test), number_(plan.number), name_(plan.name) {
  slots_.reserve(plan.modules.size());
  for (const ModuleSpec& spec : plan.modules) add(spec.info, spec.params, spec.location);
}

Maneuver::Maneuver(int test, int number, std::string name,
                   const std::vector<std::pair<std::shared_ptr<const ModuleInfo>, ParamValues>>& modules)
    : test_(test), number_(number), name_(std::move(name)) {
  slots_.reserve(modules.size());
  for (const auto& [info, params] : modules) add(info, params, {});
}

void Maneuver::add(std::shared_ptr<const ModuleInfo> info, const ParamValues& params, const config::Location& where) {
  if (!info) throw std::invalid_argument("maneuver '" + name_ + "': module without a registry entry");
  Slot s;
  s.name = info->name;
  s.kind = info->kind;
  s.allowed = info->effective_writes();
  s.from_plugin = info->library != nullptr;
  s.who = "module '" + s.name + "'" + (s.from_plugin ? " of plugin '" + info->origin + "'" : std::string(" (built-in)"));
  s.site = s.who + (where.file.empty() ? "" : " at " + where.str());
  s.where = where;
  try {
    PluginCallScope running(s.from_plugin ? s.site.c_str() : nullptr);
    s.instance = instantiate(std::move(info), params);
  } catch (...) {
    throw_module_error(s.who, where, "its factory");
  }
  slots_.push_back(std::move(s));
}

void Maneuver::reset() {
  for (Slot& s : slots_) {
    try {
      PluginCallScope running(s.from_plugin ? s.site.c_str() : nullptr);
      s.instance->reset();
    } catch (...) {
      throw_module_error(s.who, s.where, "reset");
    }
  }
  first_step_ = true;
}

void Maneuver::step(const ControlInputs& in, ControlOutputs& out, ContractLog* log, ModuleKindTimes* times) {
  if (first_step_) {
    State hold;
    hold.position = in.estimate.position;
    hold.attitude = in.estimate.attitude;
    out.target = hold;
    out.error = find_error(hold, in.estimate);
    first_step_ = false;
  }
  out.control.setZero();
  out.on_times_ms.fill(0);
  out.terminate = false;
  out.next_maneuver = kNextManeuver;
  out.control_frequency.reset();
  out.consumed_command = false;
  out.outbox.clear();

  // One module's step. Plugin modules are marked for the crash handler (a pointer store); whatever
  // any module throws ends the maneuver as a located ModuleError (no cost unless thrown).
  auto run = [](Slot& s, detail::StepFrame& frame) {
    try {
      PluginCallScope running(s.from_plugin ? s.site.c_str() : nullptr);
      s.instance.module->run(frame);
    } catch (...) {
      throw_module_error(s.who, s.where, "step");
    }
  };
  auto timed_run = [&](Slot& s, detail::StepFrame& frame) {
    if (!times) return run(s, frame);
    const auto t0 = std::chrono::steady_clock::now();
    run(s, frame);
    (*times)[static_cast<std::size_t>(s.kind)] +=
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0).count();
  };
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    Slot& s = slots_[i];
    detail::StepFrame frame{&in, &out, 0};
    if (!log) {
      timed_run(s, frame);
      continue;
    }
    const ControlOutputs before = out;
    timed_run(s, frame);
    const unsigned wrote = frame.written | changes(before, out);
    auto report = [&](const char* rule) {
      log->record(ContractViolation{test_, number_, static_cast<int>(i), s.name.c_str(), s.kind, rule});
    };
    if (const unsigned bad = wrote & ~s.allowed) report(forbidden_rule(s.kind, bad));
    switch (s.kind) {
      case ModuleKind::Command:
        if (!(frame.written & kWriteTarget)) report("command did not write the target state (4.3.2 rule 1)");
        if (!(frame.written & kWriteError)) report("command did not call find_error (4.3.2 rule 2)");
        break;
      case ModuleKind::Controller:
        if (!(frame.written & kWriteControl)) report("controller wrote no control (4.3.3 rule 1)");
        break;
      case ModuleKind::Mixer:
        if (!(frame.written & kWriteOnTimes)) report("mixer wrote no thruster on-times (4.3.4 rule 1)");
        break;
      default: break;
    }
  }
}

// --- runner -------------------------------------------------------------------------------------

ManeuverRunner::ManeuverRunner(const Plan& plan, int sphere_id) : sphere_id_(sphere_id) {
  const SpherePlan* sp = plan.sphere(sphere_id);
  if (!sp) throw std::invalid_argument("plan '" + plan.name() + "' has no sphere " + std::to_string(sphere_id));
  if (plan.unchecked_modules() > 0)
    throw std::invalid_argument("plan '" + plan.name() + "' was read without loading its plugins: it cannot fly");
  for (const TestPlan& t : sp->tests) {
    TestSet set;
    set.number = t.number;
    set.maneuvers.reserve(t.maneuvers.size());
    for (const ManeuverPlan& m : t.maneuvers) set.maneuvers.emplace_back(t.number, m);
    tests_.push_back(std::move(set));
  }
}

const ManeuverRunner::TestSet* ManeuverRunner::find_test(int test) const {
  for (const TestSet& t : tests_)
    if (t.number == test) return &t;
  return nullptr;
}

int ManeuverRunner::maneuver_count(int test) const {
  const TestSet* t = find_test(test);
  return t ? static_cast<int>(t->maneuvers.size()) : 0;
}

void ManeuverRunner::start(int test, int maneuver) {
  TestSet* t = nullptr;
  for (TestSet& set : tests_)
    if (set.number == test) t = &set;
  if (!t || maneuver < 1 || maneuver > static_cast<int>(t->maneuvers.size()))
    throw std::out_of_range("sphere " + std::to_string(sphere_id_) + " has no maneuver " + std::to_string(maneuver) +
                            " in test " + std::to_string(test));
  current_ = &t->maneuvers[static_cast<std::size_t>(maneuver - 1)];
  current_->reset();
}

const Maneuver& ManeuverRunner::current() const {
  if (!current_) throw std::logic_error("no current maneuver");
  return *current_;
}

void ManeuverRunner::step(const ControlInputs& in, ControlOutputs& out) {
  if (current_) current_->step(in, out, log_, times_);
}

int ManeuverRunner::clamp_to_test(int maneuver) const {
  if (maneuver == kTestDone || maneuver < 1 || maneuver > maneuver_count(test())) return kTestDone;
  return maneuver;
}

int ManeuverRunner::next_after(const ControlOutputs& out, const SphereShared& shared) const {
  if (!current_) return kTestDone;
  int next = maneuver() + 1;  // "otherwise increment maneuver number"
  if (shared.forced.valid && !shared.forced.terminate_now) {
    if (shared.forced.maneuver != kNextManeuver) next = shared.forced.maneuver;  // forced takes preference
  } else if (out.next_maneuver != kNextManeuver) {
    next = out.next_maneuver;
  }
  return clamp_to_test(next);
}

int ManeuverRunner::forced_switch(const SphereShared& shared, double test_time) const {
  if (!current_ || !shared.forced.valid || !shared.forced.terminate_now) return 0;
  if (test_time + 1e-9 < shared.forced.at_test_time) return 0;
  return clamp_to_test(shared.forced.maneuver == kNextManeuver ? maneuver() + 1 : shared.forced.maneuver);
}

// --- housekeeping maneuvers (B.3.6) ----------------------------------------------------------------

namespace {
using Entry = std::pair<std::shared_ptr<const ModuleInfo>, ParamValues>;

Entry entry(const Registry& r, const char* name, const std::vector<std::pair<std::string, std::vector<double>>>& p) {
  auto info = r.find(name);
  if (!info) throw std::invalid_argument(std::string("housekeeping needs the built-in module '") + name + "'");
  return {info, make_params(*info, p)};
}

std::vector<Entry> station_keeping_entries(const Registry& r, const HousekeepingGains& g) {
  return {entry(r, "regulate", {}),
          entry(r, "control_attitude_nlpd", {{"gain_angle", {g.gain_angle}}, {"gain_rate", {g.gain_rate}}}),
          entry(r, "control_position_pd", {{"gain_pos", {g.gain_pos}}, {"gain_vel", {g.gain_vel}}}),
          entry(r, "mix_simple", {{"min_pulse_ms", {static_cast<double>(g.min_pulse_ms)}}})};
}
}  // namespace

Maneuver make_station_keeping(const Registry& registry, const HousekeepingGains& gains) {
  return Maneuver(0, 0, "station keeping", station_keeping_entries(registry, gains));
}

Maneuver make_null_velocity(const Registry& registry, const HousekeepingGains& gains) {
  auto modules = station_keeping_entries(registry, gains);
  modules.push_back(entry(registry, "terminate_hold_vel", {{"threshold", {gains.hold_velocity}}, {"hold_time", {gains.hold_time}}}));
  modules.push_back(entry(registry, "terminate_elapsed", {{"time", {gains.timeout}}}));
  return Maneuver(0, 0, "null residual velocity", modules);
}

}  // namespace spheres::sci
