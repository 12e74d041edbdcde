#include "spheres/estimation/pads_config.hpp"

#include <filesystem>

#include "spheres/config/paths.hpp"

namespace spheres::estimation {
namespace {

using config::Node;
using config::Range;

constexpr double kHalfPi = 1.5707963267948966;

void read(const Node& map, const char* key, double& value, const Range& range) {
  if (auto n = map.find(key)) value = n->as_double(range);
}
void read(const Node& map, const char* key, int& value, int lo, int hi) {
  if (auto n = map.find(key)) value = n->as_int(lo, hi);
}
void read(const Node& map, const char* key, bool& value) {
  if (auto n = map.find(key)) value = n->as_bool();
}
void expect_map(const Node& n) {
  if (!n.is_map()) n.fail("expected a map");
}

void read_logic(const Node& n, LogicConfig& c) {
  expect_map(n);
  n.expect_keys({"range_min", "range_max", "min_receivers", "max_direction_residual", "max_receiver_angle",
                 "expected_range_tolerance", "jump_tolerance", "max_speed", "jump_reset_count",
                 "max_transmitter_angle", "eigenvalue_gap"});
  read(n, "range_min", c.range_min, Range::closed(0.0, 10.0));
  read(n, "range_max", c.range_max, Range::closed(0.0, 10.0));
  if (c.range_max <= c.range_min) n.at(n.has("range_max") ? "range_max" : "range_min").fail("range_max must exceed range_min");
  read(n, "min_receivers", c.min_receivers, 3, 4);
  read(n, "max_direction_residual", c.max_direction_residual, Range::positive());
  read(n, "max_receiver_angle", c.max_receiver_angle, Range{0.0, kHalfPi, false, true});
  read(n, "expected_range_tolerance", c.expected_range_tolerance, Range::positive());
  read(n, "jump_tolerance", c.jump_tolerance, Range::positive());
  read(n, "max_speed", c.max_speed, Range::non_negative());
  read(n, "jump_reset_count", c.jump_reset_count, 1, 1000);
  read(n, "max_transmitter_angle", c.max_transmitter_angle, Range{0.0, kHalfPi, false, true});
  read(n, "eigenvalue_gap", c.eigenvalue_gap, Range{0.0, 1.0, false, false});
}

void read_thesis(const Node& n, ThesisConfig& c) {
  expect_map(n);
  n.expect_keys({"q_position", "q_velocity", "p0_position", "p0_velocity", "range_variance", "reacquire_after"});
  read(n, "q_position", c.q_position, Range::non_negative());
  read(n, "q_velocity", c.q_velocity, Range::non_negative());
  read(n, "p0_position", c.p0_position, Range::positive());
  read(n, "p0_velocity", c.p0_velocity, Range::positive());
  read(n, "range_variance", c.range_variance, Range::positive());
  read(n, "reacquire_after", c.reacquire_after, 1, 1000);
}

void read_saturation(const Node& n, SaturationConfig& c) {
  expect_map(n);
  n.expect_keys({"torque_sigma", "accel_sigma", "rate_sigma0"});
  read(n, "torque_sigma", c.torque_sigma, Range::closed(0.0, 10.0));
  read(n, "accel_sigma", c.accel_sigma, Range::closed(0.0, 100.0));
  read(n, "rate_sigma0", c.rate_sigma0, Range::closed(0.0, 10.0));
}

void read_mekf(const Node& n, MekfConfig& c) {
  expect_map(n);
  n.expect_keys({"range_sigma", "max_receiver_angle", "max_transmitter_angle", "gyro_noise", "gyro_bias_walk",
                 "accel_noise", "accel_bias_walk", "thrust_sampling", "thrust_threshold", "sigma0_position", "sigma0_velocity", "sigma0_attitude",
                 "sigma0_gyro_bias", "sigma0_accel_bias", "range_gate_sigma", "transmitter_gate_probability",
                 "inter_sphere", "peer_sigma", "reacquire_after", "reacquire_min_used"});
  read(n, "range_sigma", c.range_sigma, Range::closed(1e-5, 1.0));
  read(n, "max_receiver_angle", c.max_receiver_angle, Range{0.0, kHalfPi, false, true});
  read(n, "max_transmitter_angle", c.max_transmitter_angle, Range{0.0, kHalfPi, false, true});
  read(n, "gyro_noise", c.gyro_noise, Range::closed(1e-9, 1.0));
  read(n, "gyro_bias_walk", c.gyro_bias_walk, Range::closed(0.0, 1.0));
  read(n, "accel_noise", c.accel_noise, Range::closed(1e-9, 10.0));
  read(n, "accel_bias_walk", c.accel_bias_walk, Range::closed(0.0, 10.0));
  read(n, "thrust_sampling", c.thrust_sampling, Range::closed(0.0, 10.0));
  read(n, "thrust_threshold", c.thrust_threshold, Range::closed(0.0, 10.0));
  read(n, "sigma0_position", c.sigma0_position, Range::closed(1e-6, 10.0));
  read(n, "sigma0_velocity", c.sigma0_velocity, Range::closed(1e-6, 10.0));
  read(n, "sigma0_attitude", c.sigma0_attitude, Range::closed(1e-6, 3.2));
  read(n, "sigma0_gyro_bias", c.sigma0_gyro_bias, Range::closed(1e-9, 1.0));
  read(n, "sigma0_accel_bias", c.sigma0_accel_bias, Range::closed(1e-9, 1.0));
  read(n, "range_gate_sigma", c.range_gate_sigma, Range::closed(1.0, 1000.0));
  read(n, "transmitter_gate_probability", c.transmitter_gate_probability, Range{0.5, 1.0, true, false});
  read(n, "inter_sphere", c.inter_sphere);
  read(n, "peer_sigma", c.peer_sigma, Range::closed(0.0, 1.0));
  read(n, "reacquire_after", c.reacquire_after, 1, 1000);
  read(n, "reacquire_min_used", c.reacquire_min_used, Range::closed(0.0, 1.0));
}

}  // namespace

const char* filter_name(FilterKind kind) { return kind == FilterKind::Mekf ? "mekf" : "thesis"; }

PadsConfig default_pads_config(config::Documents* docs) {
  PadsConfig c;
  c.bias_table_source = pads_bias_table_path(nullptr);
  c.bias_table = load_bias_table(c.bias_table_source, docs);
  return c;
}

std::string pads_bias_table_path(const Node* pads) {
  if (!pads) return config::resolve("pads", "bias_table");
  std::string table = "bias_table";
  std::optional<Node> table_node = pads->find("bias_table");
  if (table_node) table = table_node->as_string();
  if (table == "none") return "";
  const bool is_path = table.find('/') != std::string::npos || std::filesystem::path(table).extension() == ".yaml";
  std::string target = table;
  if (is_path && std::filesystem::path(table).is_relative() && table_node)
    target = (std::filesystem::path(table_node->file()).parent_path() / table).string();
  try {
    return config::resolve("pads", target);
  } catch (const config::ConfigError& e) {
    if (table_node) table_node->fail(e.message() + (is_path ? " (" + target + ")" : ""));
    throw;
  }
}

PadsConfig parse_pads_config(const Node& pads, config::Documents* docs) {
  expect_map(pads);
  pads.expect_keys({"filter", "acquire", "global_rate", "bias_table", "logic", "thesis", "mekf", "saturation"});
  PadsConfig c;
  // pads.globalPeriod (B.2.2) as a rate: the PADS master's IR flashes, 0–8 Hz (3.2.2); 0 = none.
  if (auto g = pads.find("global_rate")) c.global_rate = g->as_double(config::Range::closed(0.0, 8.0));
  if (auto f = pads.find("filter")) c.filter = f->as_enum({"thesis", "mekf"}) == "mekf" ? FilterKind::Mekf : FilterKind::Thesis;
  read(pads, "acquire", c.acquire);
  const std::string table = pads_bias_table_path(&pads);
  if (!table.empty()) {
    c.bias_table_source = table;
    c.bias_table = load_bias_table(c.bias_table_source, docs);
  }
  if (auto n = pads.find("logic")) read_logic(*n, c.logic);
  if (auto n = pads.find("thesis")) read_thesis(*n, c.thesis);
  if (auto n = pads.find("mekf")) read_mekf(*n, c.mekf);
  if (auto n = pads.find("saturation")) read_saturation(*n, c.saturation);
  return c;
}

}  // namespace spheres::estimation
