#include "spheres/estimation/bias_table.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "spheres/config/documents.hpp"

namespace spheres::estimation {
namespace {

// Index i of the interval [x_i, x_{i+1}] holding x (clamped) and the weight of x_{i+1}.
void locate(const std::vector<double>& nodes, double x, std::size_t& i, double& w) {
  const std::size_t n = nodes.size();
  if (x <= nodes.front()) {
    i = 0;
    w = 0.0;
    return;
  }
  if (x >= nodes.back()) {
    i = n - 2;
    w = 1.0;
    return;
  }
  i = 0;
  while (i + 2 < n && x > nodes[i + 1]) ++i;
  w = (x - nodes[i]) / (nodes[i + 1] - nodes[i]);
}

bool increasing(const std::vector<double>& v) {
  if (v.size() < 2) return false;
  for (std::size_t i = 1; i < v.size(); ++i)
    if (!(v[i] > v[i - 1])) return false;
  return true;
}

}  // namespace

BiasTable::BiasTable(std::vector<double> phi, std::vector<double> psi, std::vector<double> range,
                     std::vector<double> values)
    : phi_(std::move(phi)), psi_(std::move(psi)), range_(std::move(range)), values_(std::move(values)) {
  if (!increasing(phi_) || !increasing(psi_) || !increasing(range_))
    throw std::invalid_argument("bias table nodes must be at least two, strictly increasing");
  if (values_.size() != phi_.size() * psi_.size() * range_.size())
    throw std::invalid_argument("bias table values do not match the nodes");
}

double BiasTable::operator()(double phi, double psi, double range) const {
  if (values_.empty() || !std::isfinite(phi) || !std::isfinite(psi) || !std::isfinite(range)) return 0.0;
  std::size_t i = 0, j = 0, k = 0;
  double wi = 0.0, wj = 0.0, wk = 0.0;
  locate(phi_, phi, i, wi);
  locate(psi_, psi, j, wj);
  locate(range_, range, k, wk);
  double out = 0.0;
  for (std::size_t a = 0; a < 2; ++a)
    for (std::size_t b = 0; b < 2; ++b)
      for (std::size_t c = 0; c < 2; ++c) {
        const double w = (a ? wi : 1.0 - wi) * (b ? wj : 1.0 - wj) * (c ? wk : 1.0 - wk);
        if (w != 0.0) out += w * value(i + a, j + b, k + c);
      }
  return out;
}

BiasTable parse_bias_table(const config::Node& root) {
  using config::Range;
  root.expect_keys({"format", "source", "phi", "psi", "range", "bias"});
  const config::Node format = root.at("format");
  if (format.as_string() != "spheres-pads-bias/1")
    format.fail("unsupported format '" + format.as_string() + "' (expected spheres-pads-bias/1)");
  auto nodes = [&](const char* key, const Range& r) {
    const config::Node n = root.at(key);
    if (!n.is_sequence() || n.size() < 2) n.fail("expected a list of at least two nodes");
    std::vector<double> v;
    for (const config::Node& e : n.elements()) {
      v.push_back(e.as_double(r));
      if (v.size() > 1 && !(v.back() > v[v.size() - 2])) e.fail("nodes must be strictly increasing");
    }
    return v;
  };
  const double half_pi = 1.5707963267948966;
  std::vector<double> phi = nodes("phi", Range::closed(0.0, half_pi));
  std::vector<double> psi = nodes("psi", Range::closed(0.0, half_pi));
  std::vector<double> range = nodes("range", Range::closed(0.0, 10.0));
  const config::Node bias = root.at("bias");
  if (!bias.is_sequence() || bias.size() != phi.size())
    bias.fail("expected " + std::to_string(phi.size()) + " blocks (one per phi node)");
  std::vector<double> values;
  for (const config::Node& block : bias.elements()) {
    if (!block.is_sequence() || block.size() != psi.size())
      block.fail("expected " + std::to_string(psi.size()) + " rows (one per psi node)");
    for (const config::Node& row : block.elements()) {
      const Eigen::VectorXd r = row.as_vector(static_cast<int>(range.size()), Range::closed(-0.5, 0.5));
      for (Eigen::Index k = 0; k < r.size(); ++k) values.push_back(r[k]);
    }
  }
  return BiasTable(std::move(phi), std::move(psi), std::move(range), std::move(values));
}

BiasTable load_bias_table(const std::string& path, config::Documents* docs) {
  return parse_bias_table(config::load_document(path, docs));
}

std::string bias_table_yaml(const BiasTable& t, const std::string& header) {
  std::ostringstream o;
  auto num = [](double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", x);
    return std::string(buf);
  };
  auto list = [&](const std::vector<double>& v) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + num(v[i]);
    return s + "]";
  };
  std::istringstream h(header);
  for (std::string line; std::getline(h, line);) o << "# " << line << "\n";
  o << "format: spheres-pads-bias/1\n";
  o << "source: " << "calibration\n";
  o << "phi: " << list(t.phi_nodes()) << "     # rad, receiver angle (Eq. 3.23)\n";
  o << "psi: " << list(t.psi_nodes()) << "     # rad, transmitter angle (Eq. 3.25)\n";
  o << "range: " << list(t.range_nodes()) << "   # m\n";
  o << "bias:   # m, [phi node][psi node][range node]\n";
  for (std::size_t i = 0; i < t.phi_nodes().size(); ++i) {
    o << "  - # phi = " << num(t.phi_nodes()[i]) << "\n";
    for (std::size_t j = 0; j < t.psi_nodes().size(); ++j) {
      std::vector<double> row;
      for (std::size_t k = 0; k < t.range_nodes().size(); ++k) row.push_back(t.value(i, j, k));
      o << "    - " << list(row) << "\n";
    }
  }
  return o.str();
}

}  // namespace spheres::estimation
