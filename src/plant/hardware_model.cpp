// The plant-only sections of the vehicle and testbed files (hardware_model.hpp). Core's parsers
// accept these keys without reading them; the checks and ranges here are the ones core applied
// before the sections moved to the plant.
#include "spheres/plant/hardware_model.hpp"

#include <string>
#include "spheres/math/constants.hpp"

namespace spheres::plant {

using config::Node;
using config::Range;

namespace {
}  // namespace

HardwareModel parse_hardware_model(const Node& root, const VehicleModel& nominal) {
  const Node n = root.at("hardware_model");
  n.expect_keys({"thrust_scatter", "valve_fall_time", "imu_sample_rate", "accel_noise", "accel_bias",
                 "accel_bias_walk", "gyro_noise", "gyro_bias", "gyro_bias_walk"});
  HardwareModel h;
  h.thrust_scatter = n.at("thrust_scatter").as_double(Range::closed(0.0, 0.5));
  h.valve_fall_time = n.at("valve_fall_time").as_double(Range::closed(0.0, 0.01));
  const Node rate = n.at("imu_sample_rate");
  h.imu_sample_rate = rate.as_double(Range::closed(1.0, 1000.0));  // below 1 Hz no estimator propagates
  if (h.imu_sample_rate > nominal.imu.max_sample_rate)
    rate.fail("exceeds imu.max_sample_rate (" + std::to_string(nominal.imu.max_sample_rate) + " Hz)");
  h.accel_noise = n.at("accel_noise").as_double(Range::closed(0.0, 1.0));
  h.accel_bias = n.at("accel_bias").as_double(Range::closed(0.0, 1.0));
  h.accel_bias_walk = n.at("accel_bias_walk").as_double(Range::closed(0.0, 1.0));
  h.gyro_noise = n.at("gyro_noise").as_double(Range::closed(0.0, 1.0));
  h.gyro_bias = n.at("gyro_bias").as_double(Range::closed(0.0, 1.0));
  h.gyro_bias_walk = n.at("gyro_bias_walk").as_double(Range::closed(0.0, 1.0));
  return h;
}

UltrasoundModel parse_ultrasound_model(const Node& root) {
  const Node n = root.at("ultrasound");
  n.expect_keys({"range_noise", "bias_receiver_60deg", "bias_transmitter_45deg", "bias_per_meter", "echo_rate",
                 "echo_extra_path", "receiver_cone", "transmitter_cone"});
  UltrasoundModel u;
  u.range_noise = n.at("range_noise").as_double(Range::closed(0.0, 0.5));
  u.bias_receiver_60deg = n.at("bias_receiver_60deg").as_double(Range::closed(0.0, 0.5));
  u.bias_transmitter_45deg = n.at("bias_transmitter_45deg").as_double(Range::closed(0.0, 0.5));
  u.bias_per_meter = n.at("bias_per_meter").as_double(Range::closed(0.0, 0.1));
  u.echo_rate = n.at("echo_rate").as_double(Range::closed(0.0, 1.0));
  const Node extra = n.at("echo_extra_path");
  const Eigen::VectorXd e = extra.as_vector(2, Range::closed(0.0, 20.0));
  if (e[0] > e[1]) extra.fail("expected [min, max] with min <= max");
  u.echo_extra_min = e[0];
  u.echo_extra_max = e[1];
  u.receiver_cone = n.at("receiver_cone").as_double(Range{0.0, kPi / 2, false, false});
  u.transmitter_cone = n.at("transmitter_cone").as_double(Range{0.0, kPi / 2, false, false});
  return u;
}

}  // namespace spheres::plant
