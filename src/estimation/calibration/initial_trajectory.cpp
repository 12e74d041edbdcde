#include "initial_trajectory.hpp"

#include <algorithm>

#include "spheres/estimation/estimator.hpp"
#include "spheres/estimation/pads_config.hpp"

namespace spheres::calibration {

std::vector<FlashState> initial_trajectory(const SphereLog& s, const Testbed& nominal,
                                           const estimation::BiasTable& bias_table) {
  estimation::PadsConfig cfg;  // code defaults: the flight software's figures
  cfg.filter = estimation::FilterKind::Mekf;
  cfg.bias_table = bias_table;
  auto est = estimation::make_estimator(cfg, s.vehicle, nominal, s.id);
  State start;
  start.position = 0.5 * (nominal.volume_min + nominal.volume_max);
  est->initialize(start, s.imu.empty() ? 0 : s.imu.front().t_us);

  double last_slot = 0.0;
  for (const Beacon& b : nominal.beacons) last_slot = std::max(last_slot, b.ping_delay);
  std::vector<FlashState> out(s.flashes.size());
  std::size_t next_state = 0;  // flash whose state is taken at the next IMU sample at or past it
  std::size_t next_frame = 0;  // flash whose frame is delivered once its pings have arrived
  auto frame_due = [&](std::size_t k) {
    double longest = 0.0;
    for (const record::Reception& r : s.flashes[k].receptions) longest = std::max(longest, r.tof);
    return s.flashes[k].t_us + static_cast<hal::Micros>((last_slot + longest) * 1e6) + 2000;
  };
  for (const hal::ImuSample& m : s.imu) {
    while (next_frame < s.flashes.size() && frame_due(next_frame) <= m.t_us) {
      hal::TofFrame f;
      f.flash_t_us = s.flashes[next_frame].t_us;
      for (const record::Reception& r : s.flashes[next_frame].receptions) {
        f.tof[r.tx][r.face][r.rx] = r.tof;
        f.valid[r.tx][r.face] = static_cast<std::uint8_t>(f.valid[r.tx][r.face] | (1U << r.rx));
      }
      est->update(f);
      ++next_frame;
    }
    est->propagate(m);
    while (next_state < s.flashes.size() && s.flashes[next_state].t_us <= m.t_us) {
      FlashState fs;
      fs.acquired = est->acquired() && next_frame > 0;
      fs.state = est->state();
      const double back = 1e-6 * static_cast<double>(m.t_us - s.flashes[next_state].t_us);
      fs.state.position -= fs.state.velocity * back;  // at the flash (at most one sample back)
      out[next_state] = fs;
      ++next_state;
    }
  }
  return out;
}

}  // namespace spheres::calibration
