#include "vehicle_report.hpp"

#include "spheres/config/paths.hpp"
#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::sim {
namespace {

template <typename M>
nlohmann::json matrix_json(const M& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(clean_zero(m(r, c)));
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json vec_json(const Vec3& v) { return {clean_zero(v.x()), clean_zero(v.y()), clean_zero(v.z())}; }

}  // namespace

nlohmann::json vehicle_report(const std::string& vehicle, std::optional<double> thrust_override,
                              std::optional<Vec3> com_override) {
  const VehicleModel v = load_vehicle(config::resolve("vehicles", vehicle));
  const double thrust = thrust_override.value_or(v.thrust);
  const Vec3 com = com_override.value_or(v.center_of_mass);
  const gnc::PairMixing pm = gnc::pair_mixing(v);  // about the body origin, as the reference prints them
  const gnc::AxisAuthority auth = gnc::axis_authority(v, thrust, com);
  nlohmann::json j;
  j["vehicle"] = v.name;
  j["source"] = v.source;
  j["geometry"] = v.geometry;
  j["thrust_n"] = thrust;
  j["moment_arm_m"] = pm.moment_arm;
  j["center_of_mass_m"] = vec_json(com);
  nlohmann::json table = nlohmann::json::array();
  for (const Thruster& t : v.thrusters)
    table.push_back({{"id", t.id}, {"position_m", vec_json(t.position)}, {"direction", vec_json(t.direction)}});
  j["thrusters"] = table;
  nlohmann::json pairs = nlohmann::json::array();
  for (const auto& p : v.pairs) pairs.push_back({p.positive, p.negative});
  j["pairs"] = pairs;
  j["pair_effectiveness"] = matrix_json(pm.pair_effectiveness);
  j["mixing_matrix"] = matrix_json(pm.mixing);
  j["effectiveness"] = matrix_json(gnc::effectiveness(v, thrust, com));
  j["max_force_n"] = vec_json(auth.max_force);
  j["max_torque_nm"] = vec_json(auth.max_torque);
  j["torque_thrusters"] = {auth.torque_thrusters[0], auth.torque_thrusters[2], auth.torque_thrusters[4]};
  j["force_thrusters"] = {auth.force_thrusters[0], auth.force_thrusters[2], auth.force_thrusters[4]};
  return j;
}

}  // namespace spheres::sim
