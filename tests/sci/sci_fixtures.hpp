// Test helpers for the SCI: a fake sphere (inputs/outputs around a module or maneuver), a fake
// radio that passes outbox messages into the other spheres' SphereShared with the executive-side
// semantics of sci::receive/after_step, and an ideal rigid-body plant for closed-loop checks.
#pragma once

#include <cmath>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "../support/temp_file.hpp"
#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/model/vehicle.hpp"
#include "spheres/sci/sci.hpp"
#include "spheres/math/constants.hpp"

namespace spheres::test {


inline const VehicleModel& flight() {
  static const VehicleModel v = load_vehicle(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/flight.yaml");
  return v;
}

inline std::string config_dir() { return SPHERES_SOURCE_CONFIG_DIR; }
inline std::string tables_dir() { return std::string(SPHERES_TEST_DATA_DIR) + "/tables"; }

/// A registry with the built-ins.
struct Builtins {
  sci::Registry registry;
  Builtins() { sci::register_builtin_modules(registry); }
  std::unique_ptr<sci::Module> make(const std::string& name,
                                    const std::vector<std::pair<std::string, std::vector<double>>>& p = {}) const {
    auto info = registry.find(name);
    REQUIRE(info);
    return info->factory(sci::make_params(*info, p));
  }
  /// Parameters with a text value (Choice) replaced after make_params.
  std::unique_ptr<sci::Module> make_when(const std::string& name, const std::string& when,
                                         std::vector<std::pair<std::string, std::vector<double>>> p = {}) const {
    auto info = registry.find(name);
    REQUIRE(info);
    std::vector<sci::ParamValue> values;
    for (const sci::ParamDecl& d : info->params) {
      sci::ParamValue v;
      v.name = d.name;
      v.type = d.type;
      if (d.type == sci::ParamType::Choice) {
        v.text = when;
      } else {
        for (const auto& [k, x] : p)
          if (k == d.name) v.numbers = x;
        REQUIRE(!v.numbers.empty());
      }
      values.push_back(v);
    }
    return info->factory(sci::ParamValues(values));
  }
  sci::Maneuver maneuver(const std::vector<std::pair<std::string, std::vector<std::pair<std::string, std::vector<double>>>>>& seq,
                         int number = 1) const {
    std::vector<std::pair<std::shared_ptr<const sci::ModuleInfo>, sci::ParamValues>> mods;
    for (const auto& [name, p] : seq) {
      auto info = registry.find(name);
      REQUIRE(info);
      mods.emplace_back(info, sci::make_params(*info, p));
    }
    return sci::Maneuver(1, number, "test maneuver", mods);
  }
};

/// One sphere's side of a step: inputs it sees, outputs modules write.
struct FakeSphere {
  int id = 1;
  int test = 1;
  int maneuver = 1;
  int pads_master = 0;
  double test_time = 0.0;
  double maneuver_time = 0.0;
  double period = 0.1;
  double spheres_time = 0.0;  ///< the test-bed clock (B.2.3), shared by all spheres
  State estimate;
  sci::SphereShared shared;
  sci::ControlOutputs out;
  const VehicleModel* vehicle = &flight();

  sci::ControlInputs inputs() const {
    return sci::ControlInputs{id, test, maneuver, test_time, maneuver_time, period, estimate, shared, *vehicle, pads_master,
                              spheres_time};
  }
  /// One step of a single module on the fake context (no per-step clearing).
  unsigned run(sci::Module& m) { return sci::step_module(m, inputs(), out); }
  /// One step of a maneuver.
  void run(sci::Maneuver& m, sci::ContractLog* log = nullptr) { m.step(inputs(), out, log); }
  void advance() {
    test_time += period;
    maneuver_time += period;
  }
  void new_maneuver(int number) {
    maneuver = number;
    maneuver_time = 0.0;
    sci::begin_maneuver(shared, number);
  }
};

/// The fake radio: every message in `from`'s outbox reaches each addressed sphere in `to`.
inline void deliver(FakeSphere& from, std::initializer_list<FakeSphere*> to) {  // no heap: used inside allocation checks
  for (const sci::SciMessage& m : from.out.outbox)
    for (FakeSphere* s : to)
      if (s != &from && (m.to_mask & sci::sphere_bit(s->id))) {
        sci::SciMessage heard = m;
        heard.sent_at = from.spheres_time;  // the radio header's sender time (radio_protocol.hpp)
        sci::receive(heard, from.id, s->shared);
      }
  sci::after_step(from.out, from.id, from.maneuver, from.shared);
}

inline State at(const Vec3& p, const Quaternion& q = Quaternion::identity()) {
  State s;
  s.position = p;
  s.attitude = q;
  return s;
}

/// Ideal rigid body driven by thruster on-times at 1 kHz: each thruster pushes with φ along its
/// direction at its position once its valve has been open for longer than τ (Eq. 2.3),
/// about the vehicle's centre of mass; zero gravity; the estimate is the truth.
class IdealPlant {
 public:
  explicit IdealPlant(const VehicleModel& v, const State& initial) : v_(v), s_(initial) {
    e_ = gnc::effectiveness(v, v.thrust, v.center_of_mass);
    tau_ms_ = static_cast<int>(std::lround(v.solenoid_delay * 1000.0));
  }
  const State& state() const { return s_; }
  double propellant_ms() const { return used_ms_; }
  /// Applies on-times for one control period of `period_ms` milliseconds.
  void fly(const std::array<int, kThrusterCount>& on, int period_ms) {
    const Mat3 I = v_.inertia, Iinv = v_.inertia.inverse();
    for (int k = 0; k < period_ms; ++k) {
      ThrusterVector f = ThrusterVector::Zero();
      for (int j = 0; j < kThrusterCount; ++j) {
        const bool open = k < on[static_cast<std::size_t>(j)];
        open_ms_[static_cast<std::size_t>(j)] = open ? open_ms_[static_cast<std::size_t>(j)] + 1 : 0;
        if (open) used_ms_ += 1.0;
        if (open && open_ms_[static_cast<std::size_t>(j)] > tau_ms_) f[j] = 1.0;
      }
      const Vec6 w = e_ * f;  // body wrench
      const double dt = 1e-3;
      const Vec3 a = theta(s_.attitude).transpose() * w.head<3>() / v_.mass;
      s_.velocity += a * dt;
      s_.position += s_.velocity * dt;
      const Vec3 wdot = Iinv * (w.tail<3>() - s_.rate.cross(I * s_.rate));
      s_.rate += wdot * dt;
      s_.attitude = normalized(propagate(s_.attitude, s_.rate, dt));
    }
  }

 private:
  const VehicleModel& v_;
  State s_;
  Effectiveness e_;
  int tau_ms_ = 5;
  std::array<int, kThrusterCount> open_ms_{};
  double used_ms_ = 0.0;
};

/// Minimal housekeeping for flying a plan's test in tests: start at maneuver 1, step at the
/// control frequency, follow terminations (B.3.6 order), stop at test done or a time limit.
struct Flight {
  struct Record {
    int maneuver;
    double start_time;
    double end_time;
  };
  std::vector<Record> maneuvers;
  bool done = false;
};

}  // namespace spheres::test
