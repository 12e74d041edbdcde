// Test equipment for the PADS tests: plant scenarios from tests/data, and a harness that feeds one
// sphere's sensor stream to an estimator, lets a test tamper with it (drop IMU samples, edit times
// of flight) and records the estimate's error against the plant's truth at every IMU sample.
#pragma once

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "spheres/estimation/estimator.hpp"
#include "spheres/plant/plant.hpp"

namespace spheres::test {

inline plant::PlantScenario pads_scenario(const std::string& name) {
  return plant::load_plant_scenario(std::string(SPHERES_TEST_DATA_DIR) + "/" + name);
}

/// Removes every random error (sensor noise and biases, thrust scatter, ultrasound noise and echoes);
/// keeps the ultrasound's deterministic (φ, ψ, range) bias unless `keep_bias` is false.
inline plant::PlantScenario quiet(plant::PlantScenario sc, bool keep_bias = true) {
  for (auto& s : sc.spheres) {
    plant::HardwareModel& h = s.hardware;
    h.thrust_scatter = h.accel_noise = h.accel_bias = h.accel_bias_walk = 0.0;
    h.gyro_noise = h.gyro_bias = h.gyro_bias_walk = 0.0;
  }
  plant::UltrasoundModel& u = sc.ultrasound;
  u.range_noise = u.echo_rate = 0.0;
  if (!keep_bias) u.bias_receiver_60deg = u.bias_transmitter_45deg = u.bias_per_meter = 0.0;
  return sc;
}

inline estimation::PadsConfig pads_config(estimation::FilterKind kind) {
  estimation::PadsConfig c = estimation::default_pads_config();
  c.filter = kind;
  return c;
}

/// A truth-independent start: the volume centre, identity attitude, at rest.
inline State rough_start(const Testbed& tb) {
  State s;
  s.position = 0.5 * (tb.volume_min + tb.volume_max);
  return s;
}

struct ErrorSample {
  double t = 0.0;
  double position = 0.0;  ///< [m]
  double velocity = 0.0;  ///< [m/s]
  double attitude = 0.0;  ///< [rad]
  bool finite = true;
};

class PadsHarness : public hal::HardwareListener {
 public:
  PadsHarness(plant::Plant& p, estimation::Estimator& est, int id = 1) : p_(p), est_(est), id_(id) {
    p_.hardware(id_).set_listener(this);
  }
  ~PadsHarness() override { p_.hardware(id_).set_listener(nullptr); }

  std::function<bool(double t)> drop_imu;               ///< true: this IMU sample never arrives
  std::function<void(hal::ImuSample&, double t)> tamper_imu;  ///< edit a sample before propagate()
  std::function<void(hal::TofFrame&, double t)> tamper;  ///< edit a frame before update()
  std::function<void()> before_update;                  ///< e.g. share peer states
  std::function<void(const estimation::UpdateReport&)> after_update;

  /// Runs the plant for `seconds`, this sphere flashing at `hz`.
  void run(double seconds, double hz) {
    const auto steps = static_cast<long>(std::llround(seconds * 1000.0));
    const long every = static_cast<long>(std::llround(1000.0 / hz));
    for (long k = 0; k < steps; ++k) {
      if (k % every == 0) p_.hardware(id_).request_ir_flash();
      p_.step();
    }
  }

  void on_imu(const hal::ImuSample& s) override {
    const double t = static_cast<double>(s.t_us) * 1e-6;
    if (drop_imu && drop_imu(t)) return;
    hal::ImuSample sample = s;
    if (tamper_imu) tamper_imu(sample, t);
    est_.propagate(sample);
    record(t);
  }
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame& f) override {
    hal::TofFrame frame = f;
    if (tamper) tamper(frame, static_cast<double>(f.flash_t_us) * 1e-6);
    if (before_update) before_update();
    reports.push_back(est_.update(frame));
    if (after_update) after_update(reports.back());
  }
  void on_radio(const hal::RadioPacket&) override {}

  std::vector<ErrorSample> errors;
  std::vector<estimation::UpdateReport> reports;

 private:
  void record(double t) {
    const plant::BodyState& truth = p_.truth(id_);
    const State& e = est_.state();
    ErrorSample s;
    s.t = t;
    s.finite = e.position.allFinite() && e.velocity.allFinite() && e.attitude.v.allFinite() && e.rate.allFinite();
    s.position = (e.position - truth.position).norm();
    s.velocity = (e.velocity - truth.velocity).norm();
    s.attitude = rotation_angle(attitude_error(truth.attitude, e.attitude));
    errors.push_back(s);
  }
  plant::Plant& p_;
  estimation::Estimator& est_;
  int id_;
};

/// RMS of one error component over t ∈ [t0, t1).
inline double rms(const std::vector<ErrorSample>& e, double t0, double t1, double ErrorSample::*field) {
  double ss = 0.0;
  int n = 0;
  for (const ErrorSample& s : e)
    if (s.t >= t0 && s.t < t1) {
      ss += (s.*field) * (s.*field);
      ++n;
    }
  return n ? std::sqrt(ss / n) : 0.0;
}

/// Largest RMS over consecutive windows of `width` seconds inside [t0, t1).
inline double worst_window(const std::vector<ErrorSample>& e, double t0, double t1, double width,
                           double ErrorSample::*field) {
  double worst = 0.0;
  for (double a = t0; a + width <= t1 + 1e-9; a += width) worst = std::max(worst, rms(e, a, a + width, field));
  return worst;
}

}  // namespace spheres::test
