// The vehicle's ManeuverProgram over the Standard Control Interface: the sphere's maneuvers from
// the loaded plan (sci::ManeuverRunner) and the two housekeeping maneuvers of B.3.6 built from the
// registry. All module instances exist before flight; step() does not allocate.
#pragma once

#include "spheres/executive/vehicle.hpp"
#include "spheres/sci/runner.hpp"

namespace spheres::exec {

class SciProgram final : public ManeuverProgram {
 public:
  SciProgram(const sci::Plan& plan, int sphere_id, const sci::Registry& registry,
             const sci::HousekeepingGains& gains = {})
      : runner_(plan, sphere_id),
        station_keep_(sci::make_station_keeping(registry, gains)),
        null_velocity_(sci::make_null_velocity(registry, gains)) {}

  int maneuver_count(int test) const override { return runner_.maneuver_count(test); }
  void start(int test, int maneuver) override {
    special_ = nullptr;
    runner_.start(test, maneuver);
  }
  void start_special(Special which) override {
    special_ = which == Special::StationKeep ? &station_keep_ : &null_velocity_;
    special_->reset();
  }
  void step(const sci::ControlInputs& in, sci::ControlOutputs& out) override {
    if (special_) special_->step(in, out, log_, times_);
    else runner_.step(in, out);
  }
  void set_module_times(sci::ModuleKindTimes* times) override {
    times_ = times;
    runner_.set_module_times(times);
  }
  /// Validation mode: contract violations of every module go here (tests).
  void set_contract_log(sci::ContractLog* log) {
    log_ = log;
    runner_.set_contract_log(log);
  }

 private:
  sci::ManeuverRunner runner_;
  sci::Maneuver station_keep_;
  sci::Maneuver null_velocity_;
  sci::Maneuver* special_ = nullptr;
  sci::ContractLog* log_ = nullptr;
  sci::ModuleKindTimes* times_ = nullptr;
};

}  // namespace spheres::exec
