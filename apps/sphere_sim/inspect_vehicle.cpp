#include "inspect_vehicle.hpp"

#include <memory>

#include <cmath>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "command.hpp"
#include "vehicle_report.hpp"

#include "spheres/config/paths.hpp"
#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/model/vehicle.hpp"

namespace spheres::app {
namespace {

using sim::clean_zero;

std::string ids(const std::vector<int>& v) {
  std::string s;
  for (int id : v) s += (s.empty() ? "" : " ") + std::to_string(id);
  return s;
}

template <typename M>
void print_matrix(const M& m, const std::vector<std::string>& col_names, const std::vector<std::string>& row_names) {
  fmt::print("{:>8}", "");
  for (const auto& c : col_names) fmt::print("{:>9}", c);
  fmt::print("\n");
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    fmt::print("{:>8}", row_names[static_cast<std::size_t>(r)]);
    for (Eigen::Index c = 0; c < m.cols(); ++c) fmt::print("{:9.4f}", clean_zero(m(r, c)));
    fmt::print("\n");
  }
}

}  // namespace

int inspect_vehicle(const InspectVehicleOptions& o) {
  const VehicleModel v = load_vehicle(config::resolve("vehicles", o.vehicle));
  const double thrust = o.thrust.value_or(v.thrust);
  const Vec3 com = o.center_of_mass.value_or(v.center_of_mass);

  const gnc::PairMixing pm = gnc::pair_mixing(v);  // about the body origin, as the reference prints them
  const Effectiveness eff = gnc::effectiveness(v, thrust, com);
  const gnc::AxisAuthority auth = gnc::axis_authority(v, thrust, com);

  std::vector<std::string> pair_names, wrench_names{"f_x", "f_y", "f_z", "m_x/r", "m_y/r", "m_z/r"};
  for (const auto& p : v.pairs) pair_names.push_back("f" + std::to_string(p.positive) + "," + std::to_string(p.negative));

  if (o.json) {
    fmt::print("{}\n", sim::vehicle_report(o.vehicle, o.thrust, o.center_of_mass).dump(2));
    return 0;
  }

  fmt::print("vehicle '{}' ({} geometry) from {}\n", v.name, v.geometry, v.source);
  fmt::print("thrust {:.4f} N per thruster, moment arm r = {:.4f} m, centre of mass [{:.4f} {:.4f} {:.4f}] m\n\n",
             thrust, pm.moment_arm, com.x(), com.y(), com.z());
  fmt::print("Thrusters (body frame; torque direction = (p - c) x d, normalised)\n");
  fmt::print("{:>3}  {:>24}  {:>12}  {:>21}  {}\n", "#", "position [m]", "force dir", "torque dir", "pair");
  for (const Thruster& t : v.thrusters) {
    const Vec3 tq = (t.position - com).cross(t.direction);
    const Vec3 td = tq.norm() > 1e-12 ? Vec3(tq.normalized()) : Vec3::Zero();
    std::string pair;
    for (const auto& p : v.pairs)
      if (p.positive == t.id || p.negative == t.id)
        pair = std::string(p.positive == t.id ? "+" : "-") + "(" + std::to_string(p.positive) + "," + std::to_string(p.negative) + ")";
    fmt::print("{:>3}  {:8.4f}{:8.4f}{:8.4f}  {:4.0f}{:4.0f}{:4.0f}  {:7.3f}{:7.3f}{:7.3f}  {}\n", t.id,
               t.position.x(), t.position.y(), t.position.z(), clean_zero(t.direction.x()), clean_zero(t.direction.y()),
               clean_zero(t.direction.z()), clean_zero(td.x()), clean_zero(td.y()), clean_zero(td.z()), pair);
  }
  fmt::print("\nPair effectiveness M^-1: pair forces -> [f; m/r] (Eq. {})\n", v.geometry == "prototype" ? "2.12-2.13" : "2.22-2.23");
  print_matrix(pm.pair_effectiveness, pair_names, wrench_names);
  fmt::print("\nMixing matrix M: [f; m/r] -> pair forces (Eq. {})\n", v.geometry == "prototype" ? "2.14" : "2.24");
  print_matrix(pm.mixing, wrench_names, pair_names);
  std::vector<std::string> thr_names, body_names{"f_x [N]", "f_y [N]", "f_z [N]", "m_x [Nm]", "m_y [Nm]", "m_z [Nm]"};
  for (int i = 1; i <= kThrusterCount; ++i) thr_names.push_back("T" + std::to_string(i));
  fmt::print("\nEffectiveness (6x12): wrench of each thruster fully open, about the centre of mass\n");
  print_matrix(eff, thr_names, body_names);
  fmt::print("\nPure body-axis authority (all other force and torque components zero)\n");
  fmt::print("{:>4}  {:>13}  {:>15}  {:<20}  {:<20}\n", "axis", "max force [N]", "max torque [Nm]", "fire for +force",
             "fire for +torque");
  for (int k = 0; k < 3; ++k)
    fmt::print("{:>4}  {:13.4f}  {:15.4f}  {:<20}  {:<20}\n", std::string(1, static_cast<char>('x' + k)), auth.max_force[k],
               auth.max_torque[k], ids(auth.force_thrusters[static_cast<std::size_t>(2 * k)]),
               ids(auth.torque_thrusters[static_cast<std::size_t>(2 * k)]));
  return 0;
}

void add_inspect_command(CLI::App& app, Action& action) {
  auto* inspect = app.add_subcommand("inspect", "Show what the software derives from a configuration");
  inspect->require_subcommand(1);
  auto* vehicle = inspect->add_subcommand("vehicle", "Thruster table, M^-1, M, effectiveness and axis authority");
  auto opt = std::make_shared<InspectVehicleOptions>();
  auto thrust = std::make_shared<double>(0.0);
  auto com = std::make_shared<std::vector<double>>();
  vehicle->add_option("vehicle", opt->vehicle, "flight, prototype, or a path to a vehicle YAML file")->required();
  auto* thrust_opt = vehicle->add_option("--thrust", *thrust, "steady thrust per thruster [N] (default: the vehicle's)");
  auto* com_opt = vehicle->add_option("--com", *com, "centre of mass X Y Z [m], body frame (default: the vehicle's)")
                      ->expected(3);
  vehicle->add_flag("--json", opt->json, "print JSON instead of tables");
  vehicle->callback([&action, opt, thrust, com, thrust_opt, com_opt] {
    action = [opt, thrust, com, thrust_opt, com_opt]() -> int {
      if (*thrust_opt) {
        if (!(*thrust > 0.0) || *thrust > 10.0) {
          fmt::print(stderr, "error: --thrust: {} is out of range (0, 10] N\n", *thrust);
          return kExitBadInput;
        }
        opt->thrust = *thrust;
      }
      if (*com_opt) {
        for (const double c : *com)
          if (!(std::fabs(c) <= kCenterOfMassLimit)) {
            fmt::print(stderr, "error: --com: {} is out of range [-{}, {}] m (the range of a vehicle file's center_of_mass)\n",
                       c, kCenterOfMassLimit, kCenterOfMassLimit);
            return kExitBadInput;
          }
        opt->center_of_mass = Vec3((*com)[0], (*com)[1], (*com)[2]);
      }
      return inspect_vehicle(*opt);
    };
  });
}

}  // namespace spheres::app
