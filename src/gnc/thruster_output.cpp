#include "spheres/gnc/thruster_output.hpp"

#include "spheres/gnc/pulse_modulation.hpp"

namespace spheres::gnc {

Vec6 body_wrench(const Quaternion& attitude, const Vec6& control) {
  Vec6 w;
  w.head<3>() = theta(normalized(attitude)) * control.head<3>();
  w.tail<3>() = control.tail<3>();
  return w;
}

std::array<int, kThrusterCount> ThrusterOutput::on_times(const ThrusterVector& force, const VehicleModel& v,
                                                         double period) {
  PulseModulation pm;
  pm.period = period;
  pm.delay = v.solenoid_delay;
  pm.min_pulse_ms = min_pulse_ms_;
  const int full = period_ms(pm);
  std::array<int, kThrusterCount> on{};
  for (std::size_t j = 0; j < on.size(); ++j) {
    on[j] = on_time_ms(force[static_cast<Eigen::Index>(j)], v.thrust, pm, held_open_[j]);
    held_open_[j] = on[j] >= full;
  }
  return on;
}

double ThrusterOutput::saturation_force(const VehicleModel& v, double period) {
  return v.thrust * (period - v.solenoid_delay) / period;
}

}  // namespace spheres::gnc
