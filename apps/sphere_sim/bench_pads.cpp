// `sphere_sim bench pads [--json]`: accuracy of both PADS filters (Ch. 3) against the plant's truth
// with the plant's default noise (testbed iss, vehicle flight), and their cost per call.
//   still  — one sphere free-floating at rest;
//   circle — one sphere driven around a horizontal circle of radius 0.48 m about the volume centre
//            in 60 s (5.0 cm/s) while spinning at 10°/s about its body z axis.
// Each case runs for 60 s with global updates at 1 Hz and at 8 Hz, the sphere itself the PADS
// master (it requests the IR flashes). Both filters read the same sensor stream of one plant run.
// The circle is flown by a truth-feedback PD controller through hal::Hardware::set_valves: test
// equipment of this benchmark, not flight software. The filters start from a truth-independent
// guess (volume centre, identity attitude, at rest) and acquire from the first global update; the
// RMS figures are over t ∈ [5 s, end], sampled at every IMU sample (100 Hz).
//
// `--write-bias-table PATH` writes the step-11 bias table (config/pads/bias_table.yaml) by
// evaluating the plant's documented (φ, ψ, range) bias law (plant::Ultrasound::bias) at the grid
// nodes: the stand-in for a laboratory calibration; flight software reads only the file.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/estimation/estimator.hpp"
#include "spheres/gnc/pulse_modulation.hpp"
#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/plant/plant.hpp"
#include "spheres/math/constants.hpp"

namespace spheres::app {
namespace {

using Clock = std::chrono::steady_clock;

struct BenchPadsOptions {
  double seconds = 60.0;
  double exclude = 5.0;
  std::uint64_t seed = 1;
  bool json = false;
  std::string write_bias_table;
};

// --- the test equipment: scenario and truth-feedback controller --------------------------------

struct Motion {
  bool circle = false;
  Vec3 center{1.0, 1.0, 1.0};
  double radius = 0.48;
  double period = 60.0;
  double spin = 10.0 * kPi / 180.0;
  double yaw0 = 40.0 * kPi / 180.0;

  double omega() const { return 2.0 * kPi / period; }
  Vec3 position(double t) const { return center + radius * Vec3(std::cos(omega() * t), std::sin(omega() * t), 0.0); }
  Vec3 velocity(double t) const { return radius * omega() * Vec3(-std::sin(omega() * t), std::cos(omega() * t), 0.0); }
  Vec3 acceleration(double t) const { return -omega() * omega() * (position(t) - center); }
  Quaternion attitude(double t) const { return from_axis_angle(Vec3::UnitZ(), yaw0 + spin * t); }
};

plant::PlantScenario make_scenario(const Motion& m, std::uint64_t seed) {
  plant::PlantScenario sc;
  sc.seed = seed;
  plant::load_plant_testbed(config::resolve("testbeds", "iss"), sc);
  plant::SphereSetup s;
  s.id = 1;
  plant::load_plant_vehicle(config::resolve("vehicles", "flight"), s);
  if (m.circle) {
    s.initial.position = m.position(0.0);
    s.initial.velocity = m.velocity(0.0);
    s.initial.attitude = m.attitude(0.0);
    s.initial.rate = Vec3(0.0, 0.0, m.spin);
  } else {
    s.initial.position = Vec3(1.15, 0.90, 1.05);
    s.initial.attitude = from_axis_angle(Vec3(0.3, -0.5, 0.8), 100.0 * kPi / 180.0);
  }
  sc.spheres.push_back(s);
  return sc;
}

// PD on the truth: force in the global frame, torque in the body frame, mixed to thruster on-times
// for the next 100 ms (Eqs. 2.24/2.25, pulse modulation of Section 2.2).
class TruthController {
 public:
  TruthController(const VehicleModel& v, const Motion& m)
      : v_(v), m_(m), mixing_(gnc::pair_mixing(v, v.center_of_mass)) {
    pm_.period = kPeriod;
    pm_.delay = v.solenoid_delay;
  }
  void step(plant::Plant& p, std::int64_t tick) {
    const double t = static_cast<double>(tick) * 1e-3;
    const plant::BodyState& s = p.truth(1);
    const double mass = p.thrusters(1).mass();
    const Vec3 f_global = mass * (m_.acceleration(t) + 0.3 * (m_.position(t) - s.position) +
                                  1.2 * (m_.velocity(t) - s.velocity));
    Quaternion qe = attitude_error(m_.attitude(t), s.attitude);
    if (qe.q4() < 0.0) qe = Quaternion(-qe.v);
    const Vec3 att_err = 2.0 * qe.vec();
    const Vec3 torque = v_.inertia * (0.8 * att_err + 1.6 * (Vec3(0.0, 0.0, m_.spin) - s.rate));
    Vec6 wrench;
    wrench << theta(s.attitude) * f_global, torque;
    const ThrusterVector forces = gnc::split_pairs(v_, gnc::pair_forces(mixing_, wrench));
    struct Pulse {
      int ms;
      int id;
    };
    std::vector<Pulse> pulses;
    std::uint16_t mask = 0;
    for (int j = 0; j < kThrusterCount; ++j) {
      const int ms = gnc::on_time_ms(forces[j], v_.thrust, pm_);
      if (ms <= 0) continue;
      pulses.push_back({ms, j});
      mask = static_cast<std::uint16_t>(mask | (1U << j));
    }
    std::sort(pulses.begin(), pulses.end(), [](const Pulse& a, const Pulse& b) { return a.ms < b.ms; });
    hal::Hardware& hw = p.hardware(1);
    hw.set_valves({tick, mask});
    for (const Pulse& pulse : pulses) {
      mask = static_cast<std::uint16_t>(mask & ~(1U << pulse.id));
      hw.set_valves({tick + pulse.ms, mask});
    }
  }
  static constexpr double kPeriod = 0.1;

 private:
  const VehicleModel& v_;
  Motion m_;
  gnc::PairMixing mixing_;
  gnc::PulseModulation pm_;
};

// --- the filters under test --------------------------------------------------------------------

struct Track {
  std::unique_ptr<estimation::Estimator> est;
  double pos_sq = 0, vel_sq = 0, att_sq = 0;
  std::uint64_t n = 0;
  std::vector<double> prop_us, update_us;  // every call's wall time
  std::uint64_t updates = 0, ranges = 0, accepted = 0;
};

class Harness : public hal::HardwareListener {
 public:
  Harness(plant::Plant& p, std::vector<Track>& tracks, double exclude) : p_(p), tracks_(tracks), exclude_(exclude) {}
  void on_imu(const hal::ImuSample& s) override {
    const plant::BodyState& truth = p_.truth(1);
    const double t = static_cast<double>(s.t_us) * 1e-6;
    for (Track& tr : tracks_) {
      const auto t0 = Clock::now();
      tr.est->propagate(s);
      tr.prop_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      if (t < exclude_) continue;
      const State& e = tr.est->state();
      tr.pos_sq += (e.position - truth.position).squaredNorm();
      tr.vel_sq += (e.velocity - truth.velocity).squaredNorm();
      const double a = rotation_angle(attitude_error(truth.attitude, e.attitude));
      tr.att_sq += a * a;
      ++tr.n;
    }
  }
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame& f) override {
    int valid = 0;
    for (int t = 0; t < hal::kBeacons; ++t)
      for (int k = 0; k < hal::kFaces; ++k) valid += __builtin_popcount(f.valid[t][k]);
    for (Track& tr : tracks_) {
      const auto t0 = Clock::now();
      const estimation::UpdateReport r = tr.est->update(f);
      tr.update_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      ++tr.updates;
      tr.ranges += static_cast<std::uint64_t>(valid);
      tr.accepted += r.accepted ? 1 : 0;
    }
  }
  void on_radio(const hal::RadioPacket&) override {}

 private:
  plant::Plant& p_;
  std::vector<Track>& tracks_;
  double exclude_;
};

struct CaseResult {
  std::string name;
  int hz = 1;
  std::vector<Track> tracks;  // thesis, mekf
};

CaseResult run_case(const std::string& name, bool circle, int hz, const BenchPadsOptions& o) {
  Motion motion;
  motion.circle = circle;
  const plant::PlantScenario sc = make_scenario(motion, o.seed);
  plant::Plant p(sc);
  const VehicleModel& v = sc.spheres[0].vehicle;
  CaseResult res;
  res.name = name;
  res.hz = hz;
  State guess;  // truth-independent: the volume centre, identity attitude, at rest
  guess.position = 0.5 * (sc.testbed.volume_min + sc.testbed.volume_max);
  for (estimation::FilterKind kind : {estimation::FilterKind::Thesis, estimation::FilterKind::Mekf}) {
    estimation::PadsConfig cfg = estimation::default_pads_config();
    cfg.filter = kind;
    Track tr;
    tr.est = estimation::make_estimator(cfg, v, sc.testbed, 1);
    tr.est->initialize(guess, 0);
    res.tracks.push_back(std::move(tr));
  }
  Harness h(p, res.tracks, o.exclude);
  p.hardware(1).set_listener(&h);
  TruthController ctl(v, motion);
  const auto steps = static_cast<std::int64_t>(std::llround(o.seconds * 1000.0));
  const std::int64_t flash_every = 1000 / hz;
  for (std::int64_t k = 0; k < steps; ++k) {
    if (k % flash_every == 0) p.hardware(1).request_ir_flash();
    if (circle && k % 100 == 0) ctl.step(p, k);
    p.step();
  }
  p.hardware(1).set_listener(nullptr);
  return res;
}

int write_bias_table(const std::string& path) {
  plant::PlantScenario sc;
  plant::load_plant_testbed(config::resolve("testbeds", "iss"), sc);
  plant::Ultrasound us(sc.testbed, sc.ultrasound, plant::RandomStream(1, 1));
  std::vector<double> phi, psi, range, values;
  for (int i = 0; i <= 8; ++i) phi.push_back(i * 10.0 * kPi / 180.0);
  for (int i = 0; i <= 8; ++i) psi.push_back(i * 10.0 * kPi / 180.0);
  for (int i = 0; i <= 7; ++i) range.push_back(0.2 + 0.4 * i);
  for (double a : phi)
    for (double b : psi)
      for (double r : range) {
        plant::PathGeometry g;
        g.range = r;
        g.cos_phi = std::cos(a);
        g.cos_psi = std::cos(b);
        values.push_back(us.bias(g));
      }
  const estimation::BiasTable table(phi, psi, range, values);
  const std::string header =
      "PADS range-bias table for step 11 of Section 3.5: the expected range error [m] against the receiver\n"
      "angle phi (Eq. 3.23), the transmitter angle psi (Eq. 3.25) and the range; the estimator subtracts it.\n"
      "Written by `sphere_sim bench pads --write-bias-table` from the simulated ultrasound's documented\n"
      "bias law (testbed iss: (1 - cos) laws in phi and psi plus a range-proportional term), evaluated at\n"
      "the nodes - the stand-in for a laboratory calibration. Flight software reads only this file.\n"
      "Lookups are trilinear between nodes and clamped outside them.";
  std::ofstream out(path);
  out << estimation::bias_table_yaml(table, header);
  if (!out) {
    fmt::print(stderr, "error: cannot write {}\n", path);
    return 1;
  }
  fmt::print("wrote {} ({} x {} x {} nodes)\n", path, phi.size(), psi.size(), range.size());
  return 0;
}

int bench_pads(const BenchPadsOptions& o) {
  if (!o.write_bias_table.empty()) return write_bias_table(o.write_bias_table);
  struct Spec {
    const char* name;
    bool circle;
    int hz;
  };
  const Spec specs[] = {{"still", false, 1}, {"still", false, 8}, {"circle", true, 1}, {"circle", true, 8}};
  nlohmann::json cases = nlohmann::json::array();
  std::vector<double> prop_us[2], upd_us[2];
  std::uint64_t ranges = 0, upd_count = 0;
  bool meets_abs = true, meets_ratio = true;
  if (!o.json)
    fmt::print("PADS accuracy vs plant truth (testbed iss, vehicle flight, default noise, seed {}): {:.0f} s per case,\n"
               "RMS over t in [{:.0f} s, {:.0f} s] at every IMU sample; filters start at the volume centre, identity attitude\n\n"
               "{:<7} {:<7} {:>4}  {:>11} {:>13} {:>12}  {:>8}\n",
               o.seed, o.seconds, o.exclude, o.seconds, "case", "filter", "Hz", "pos RMS mm", "vel RMS mm/s",
               "att RMS deg", "accepted");
  for (const Spec& sp : specs) {
    CaseResult r = run_case(sp.name, sp.circle, sp.hz, o);
    double pos[2], att[2];
    for (std::size_t i = 0; i < r.tracks.size(); ++i) {
      const Track& t = r.tracks[i];
      const double n = static_cast<double>(std::max<std::uint64_t>(1, t.n));
      pos[i] = std::sqrt(t.pos_sq / n) * 1e3;
      const double vel = std::sqrt(t.vel_sq / n) * 1e3;
      att[i] = std::sqrt(t.att_sq / n) * 180.0 / kPi;
      cases.push_back({{"name", r.name},
                       {"filter", t.est->name()},
                       {"global_hz", r.hz},
                       {"position_rms_mm", pos[i]},
                       {"velocity_rms_mm_s", vel},
                       {"attitude_rms_deg", att[i]},
                       {"updates", t.updates},
                       {"updates_accepted", t.accepted}});
      if (!o.json)
        fmt::print("{:<7} {:<7} {:>4}  {:>11.2f} {:>13.2f} {:>12.3f}  {:>4}/{:<4}\n", r.name, t.est->name(), r.hz, pos[i], vel,
                   att[i], t.accepted, t.updates);
      prop_us[i].insert(prop_us[i].end(), t.prop_us.begin(), t.prop_us.end());
      if (r.hz == 8) upd_us[i].insert(upd_us[i].end(), t.update_us.begin(), t.update_us.end());  // 8 Hz runs
    }
    if (r.hz == 8) {
      ranges += r.tracks[0].ranges;
      upd_count += r.tracks[0].updates;
    }
    meets_abs = meets_abs && pos[1] <= 3.0 && att[1] <= 0.5;
    meets_ratio = meets_ratio && pos[1] <= 0.6 * pos[0] && att[1] <= 0.6 * att[0];
  }
  // Median per call: robust against the host stealing the CPU now and then (MACHINE.md).
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  auto mean = [](const std::vector<double>& v) {
    double sum = 0.0;
    for (double x : v) sum += x;
    return v.empty() ? 0.0 : sum / static_cast<double>(v.size());
  };
  const double thesis_update = median(upd_us[0]), mekf_update = median(upd_us[1]);
  const double thesis_prop = median(prop_us[0]), mekf_prop = median(prop_us[1]);
  const double ranges_per_update = upd_count ? static_cast<double>(ranges) / static_cast<double>(upd_count) : 0.0;
  if (o.json) {
    nlohmann::json out = {{"cases", cases},
                          {"cost_us",
                           {{"thesis_update", thesis_update},
                            {"mekf_update", mekf_update},
                            {"propagation", std::max(thesis_prop, mekf_prop)},
                            {"thesis_propagation", thesis_prop},
                            {"mekf_propagation", mekf_prop},
                            {"ranges_per_update", ranges_per_update},
                            {"statistic", "median per call"},
                            {"thesis_update_mean", mean(upd_us[0])},
                            {"mekf_update_mean", mean(upd_us[1])},
                            {"thesis_propagation_mean", mean(prop_us[0])},
                            {"mekf_propagation_mean", mean(prop_us[1])}}},
                          {"rms_window_s", {o.exclude, o.seconds}},
                          {"seed", o.seed},
                          {"targets_met", {{"mekf_absolute", meets_abs}, {"mekf_vs_thesis", meets_ratio}}}};
    fmt::print("{}\n", out.dump(2));
  } else {
    fmt::print("\ntargets: mekf <= 3 mm and <= 0.5 deg in every case: {}; mekf <= 0.6 x thesis (position and attitude): {}\n",
               meets_abs ? "met" : "NOT MET", meets_ratio ? "met" : "NOT MET");
    fmt::print("cost (median per call; updates from the 8 Hz runs, {:.1f} wall-beacon ranges per frame): thesis update "
               "{:.1f} us, mekf update {:.1f} us; propagation thesis {:.2f} us, mekf {:.2f} us (targets 50 and 2 us)\n"
               "     (means: thesis update {:.1f} us, mekf update {:.1f} us; propagation {:.2f} / {:.2f} us)\n",
               ranges_per_update, thesis_update, mekf_update, thesis_prop, mekf_prop, mean(upd_us[0]), mean(upd_us[1]),
               mean(prop_us[0]), mean(prop_us[1]));
  }
  return 0;
}

}  // namespace

void add_bench_pads_command(CLI::App& bench, Action& action) {
  auto* cmd = bench.add_subcommand("pads", "Accuracy and cost of the PADS filters (thesis, mekf) against the plant's truth");
  auto opt = std::make_shared<BenchPadsOptions>();
  cmd->add_option("--seconds", opt->seconds, "simulated seconds per case")->check(CLI::Range(10.0, 3600.0));
  cmd->add_option("--seed", opt->seed, "plant seed");
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->add_option("--write-bias-table", opt->write_bias_table,
                  "write the step-11 bias table calibrated from the plant's bias law to this path, then exit");
  cmd->callback([&action, opt] { action = [opt] { return bench_pads(*opt); }; });
}

}  // namespace spheres::app
