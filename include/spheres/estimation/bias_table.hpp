// Range-bias lookup table of step 11 (Section 3.5): the expected non-zero-mean error of a range as
// a function of the receiver angle φ (Eq. 3.23), the transmitter angle ψ (Eq. 3.25) and the range.
// The reference gives no numbers for it (3.3.2 says only that the bias depends on these three);
// flight software must not read the plant's UltrasoundModel, so the table is configuration
// (config/pads/bias_table.yaml, written by `sphere_sim bench pads --write-bias-table`, the stand-in
// for a laboratory calibration). Lookups are allocation-free (trilinear, clamped at the edges).
#pragma once

#include <string>
#include <vector>

#include "spheres/config/yaml_node.hpp"

namespace spheres::estimation {

class BiasTable {
 public:
  /// The empty table: no correction.
  BiasTable() = default;
  /// Nodes strictly increasing, at least two per axis; values[(i_phi * n_psi + i_psi) * n_range + i_range].
  /// Throws std::invalid_argument on a bad shape.
  BiasTable(std::vector<double> phi, std::vector<double> psi, std::vector<double> range, std::vector<double> values);

  bool empty() const { return values_.empty(); }
  /// Bias [m] to subtract from a measured range; φ, ψ [rad], range [m]. Non-finite input gives 0.
  double operator()(double phi, double psi, double range) const;

  const std::vector<double>& phi_nodes() const { return phi_; }
  const std::vector<double>& psi_nodes() const { return psi_; }
  const std::vector<double>& range_nodes() const { return range_; }
  double value(std::size_t i_phi, std::size_t i_psi, std::size_t i_range) const {
    return values_[(i_phi * psi_.size() + i_psi) * range_.size() + i_range];
  }

 private:
  std::vector<double> phi_, psi_, range_, values_;
};

/// Reads a `format: spheres-pads-bias/1` document (see config/pads/bias_table.yaml). Every problem
/// is a config::ConfigError naming file:line:column and key path.
BiasTable parse_bias_table(const config::Node& root);
/// parse_bias_table of a file (from `docs`, when given: config/documents.hpp).
BiasTable load_bias_table(const std::string& path, config::Documents* docs = nullptr);

/// The YAML text of a table (used by the calibration command that writes the shipped file).
std::string bias_table_yaml(const BiasTable& table, const std::string& header_comment);

}  // namespace spheres::estimation
