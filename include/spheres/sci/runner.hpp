// Running maneuvers: the framework side of the SCI that the executive drives on the control task.
//
// A Maneuver owns the module instances of one module sequence (created before flight); reset()
// resets all of them (the universal module rule of 4.3.1 as a framework guarantee) and step()
// runs them in table order. step() does not allocate. A ManeuverRunner holds every maneuver of
// one sphere's plan and switches between them; the executive's housekeeping (B.3.6, 4.5) decides
// when, using next_after() and forced_switch() for the reference's precedence rules.
//
// Validation mode (a ContractLog passed in) checks each module's contract after it ran:
// a command must write target and error, a controller the control array, a mixer the on-times,
// and no module may change what its kind may not write (compared against a snapshot, so a module
// that bypasses its context is caught too).
//
// A module that throws (anything) in its reset or step ends the maneuver with a ModuleError
// (plugin_boundary.hpp) naming the module, its plugin and its table location; while a plugin
// module's code runs, the crash handler knows which one it is.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "spheres/sci/module.hpp"
#include "spheres/sci/plan.hpp"
#include "spheres/sci/registry.hpp"

namespace spheres::sci {

struct ContractViolation {
  int test = 0;
  int maneuver = 0;
  int module_index = 0;        ///< 0-based position in the sequence
  const char* module = "";     ///< module name (owned by the Maneuver)
  ModuleKind kind = ModuleKind::Command;
  const char* rule = "";       ///< what was broken, citing 4.3.x
};

/// Fixed-capacity record of contract violations (no allocation while recording).
class ContractLog {
 public:
  static constexpr int kCapacity = 64;
  void record(const ContractViolation& v) {
    if (count_ < kCapacity) entries_[static_cast<std::size_t>(count_++)] = v;
    else ++lost_;
  }
  void clear() { count_ = lost_ = 0; }
  int size() const { return count_; }
  bool empty() const { return count_ == 0; }
  int lost() const { return lost_; }
  const ContractViolation& operator[](int i) const { return entries_[static_cast<std::size_t>(i)]; }
  const ContractViolation* begin() const { return entries_.data(); }
  const ContractViolation* end() const { return entries_.data() + count_; }

 private:
  std::array<ContractViolation, kCapacity> entries_{};
  int count_ = 0;
  int lost_ = 0;
};

/// Time spent in modules of each kind [ns], indexed by ModuleKind (profiling: sphere_sim bench
/// speed). step() reads the clock only when it is given one.
using ModuleKindTimes = std::array<std::int64_t, kModuleKindCount>;

/// One module sequence with its instances.
class Maneuver {
 public:
  Maneuver() = default;
  /// Instantiates the plan's modules (allocates; do it before flight).
  Maneuver(int test, const ManeuverPlan& plan);
  /// Instantiates from (registry entry, parameters) pairs, e.g. for housekeeping maneuvers.
  Maneuver(int test, int number, std::string name,
           const std::vector<std::pair<std::shared_ptr<const ModuleInfo>, ParamValues>>& modules);
  Maneuver(Maneuver&&) noexcept = default;
  Maneuver& operator=(Maneuver&&) noexcept = default;

  int test() const { return test_; }
  int number() const { return number_; }
  const std::string& name() const { return name_; }
  std::size_t size() const { return slots_.size(); }
  const std::string& module_name(std::size_t i) const { return slots_[i].name; }
  ModuleKind module_kind(std::size_t i) const { return slots_[i].kind; }

  /// Resets every module; the next step is the maneuver's first. Throws ModuleError.
  void reset();
  /// Runs the sequence once. Clears the per-step outputs first (control, on-times, flag, next
  /// maneuver, frequency request, outbox); target and error persist within the maneuver and
  /// start as the estimate (zero velocity and rate) and zero error. Throws ModuleError when a
  /// module throws.
  void step(const ControlInputs& in, ControlOutputs& out, ContractLog* log = nullptr, ModuleKindTimes* times = nullptr);

 private:
  struct Slot {
    ModuleInstance instance;
    std::string name;
    ModuleKind kind = ModuleKind::Command;
    unsigned allowed = 0;
    /// Formatted before flight: "module 'name' of plugin '/path.so'" (or "(built-in)") for a
    /// ModuleError, and that "at table.yaml:12:17" for the crash handler (plugin modules).
    std::string who;
    std::string site;
    config::Location where;  ///< the module's entry in the table (unknown for housekeeping)
    bool from_plugin = false;
  };
  void add(std::shared_ptr<const ModuleInfo> info, const ParamValues& params, const config::Location& where);
  int test_ = 0;
  int number_ = 0;
  std::string name_;
  std::vector<Slot> slots_;
  bool first_step_ = true;
};

/// All maneuvers of one sphere of a plan.
class ManeuverRunner {
 public:
  /// Instantiates every module of sphere `sphere_id`'s tests. Throws std::invalid_argument if
  /// the plan has no such sphere or was read without loading its plugins (unchecked modules).
  ManeuverRunner(const Plan& plan, int sphere_id);

  int sphere_id() const { return sphere_id_; }
  bool has_test(int test) const { return find_test(test) != nullptr; }
  int maneuver_count(int test) const;  ///< 0 if the test is absent
  /// Makes (test, maneuver) current and resets all its modules. Throws std::out_of_range if absent.
  void start(int test, int maneuver);
  bool active() const { return current_ != nullptr; }
  int test() const { return current_ ? current_->test() : 0; }
  int maneuver() const { return current_ ? current_->number() : 0; }
  const Maneuver& current() const;
  /// Runs the current maneuver's sequence (no-op without a current maneuver).
  void step(const ControlInputs& in, ControlOutputs& out);
  /// Validation mode for every step (null switches it off).
  void set_contract_log(ContractLog* log) { log_ = log; }
  /// Profiling: each module's time is added to its kind's entry (null switches it off).
  void set_module_times(ModuleKindTimes* times) { times_ = times; }

  /// B.3.6: the maneuver after the current one terminated with `out`. A force_next request
  /// (shared.forced, not terminate_now) takes precedence over out.next_maneuver, which takes
  /// precedence over the next number. Returns kTestDone past the last maneuver or when asked to.
  int next_after(const ControlOutputs& out, const SphereShared& shared) const;
  /// B.3.6: a force_terminate request due at `test_time` → the maneuver to switch to now
  /// (kTestDone past the end); 0 when nothing is due.
  int forced_switch(const SphereShared& shared, double test_time) const;

 private:
  struct TestSet {
    int number = 0;
    std::vector<Maneuver> maneuvers;
  };
  const TestSet* find_test(int test) const;
  int clamp_to_test(int maneuver) const;
  int sphere_id_ = 0;
  std::vector<TestSet> tests_;
  Maneuver* current_ = nullptr;
  ContractLog* log_ = nullptr;
  ModuleKindTimes* times_ = nullptr;
};

/// Gains of the housekeeping maneuvers (B.3.6 uses 0.10/0.04 and 0.5/0.2 in cm units; these are
/// SI values tuned for the flight vehicle).
struct HousekeepingGains {
  double gain_pos = 1.2;        ///< [N/m]
  double gain_vel = 3.0;        ///< [N s/m]
  double gain_angle = 0.03;     ///< [N m/rad]
  double gain_rate = 0.06;      ///< [N m s/rad]
  int min_pulse_ms = 20;        ///< mix_simple(20) in B.3.6
  double hold_velocity = 0.01;  ///< [m/s] terminate_hold_vel(1.0 cm/s, ...)
  double hold_time = 2.0;       ///< [s]
  double timeout = 10.0;        ///< [s] terminate_elapsed(10.0): disable thrusters anyway (4.2.4 rule 3)
};

/// Station keeping (4.2.4 rule 1, B.3.6 "stationkeep if no start command"): regulate +
/// control_attitude_nlpd + control_position_pd + mix_simple, no terminator.
Maneuver make_station_keeping(const Registry& registry, const HousekeepingGains& gains = {});
/// Null residual velocity after a test (4.2.4 rule 3, B.3.6 fTestDone branch): the station-keeping
/// sequence + terminate_hold_vel(hold_velocity, hold_time) + terminate_elapsed(timeout).
Maneuver make_null_velocity(const Registry& registry, const HousekeepingGains& gains = {});

}  // namespace spheres::sci
