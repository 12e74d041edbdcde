// Mixing matrices derived from the geometry tables must equal the ones the reference prints
// (Eqs. 2.13, 2.14, 2.23, 2.24), and the axis authority must agree with Tables 2.2/2.4 and
// Eqs. 2.26/2.27 (with the 2.26 erratum, docs/DESIGN.md §1).
#include <algorithm>

#include <catch2/catch.hpp>

#include "spheres/gnc/thruster_mixing.hpp"
#include "spheres/model/vehicle.hpp"

using namespace spheres;

namespace {

VehicleModel vehicle(const char* name) {
  return load_vehicle(std::string(SPHERES_SOURCE_CONFIG_DIR) + "/vehicles/" + name + ".yaml");
}

Mat6 rows(std::initializer_list<std::initializer_list<double>> r) {
  Mat6 m;
  int i = 0;
  for (const auto& row : r) {
    int j = 0;
    for (double x : row) m(i, j++) = x;
    ++i;
  }
  return m;
}

// Eq. 2.13
const Mat6 kMinvPrototype = rows({{-1, 0, 0, 0, 0, -1},
                                  {0, 1, 0, -1, 0, 0},
                                  {0, 0, -1, 0, -1, 0},
                                  {0, 1, 1, 1, -1, 0},
                                  {1, 0, 1, 0, -1, -1},
                                  {-1, -1, 0, -1, 0, 1}});
// Eq. 2.14
const Mat6 kMPrototype = rows({{-0.5, 0, 0, -0.25, 0.25, -0.25},
                               {0, 0.5, 0, 0.25, -0.25, -0.25},
                               {0, 0, -0.5, 0.25, 0.25, 0.25},
                               {0, -0.5, 0, 0.25, -0.25, -0.25},
                               {0, 0, -0.5, -0.25, -0.25, -0.25},
                               {-0.5, 0, 0, 0.25, -0.25, 0.25}});
// Eq. 2.23
const Mat6 kMinvFlight = rows({{1, 1, 0, 0, 0, 0},
                               {0, 0, 1, 1, 0, 0},
                               {0, 0, 0, 0, 1, 1},
                               {0, 0, 0, 0, 1, -1},
                               {1, -1, 0, 0, 0, 0},
                               {0, 0, 1, -1, 0, 0}});
// Eq. 2.24
const Mat6 kMFlight = rows({{0.5, 0, 0, 0, 0.5, 0},
                            {0.5, 0, 0, 0, -0.5, 0},
                            {0, 0.5, 0, 0, 0, 0.5},
                            {0, 0.5, 0, 0, 0, -0.5},
                            {0, 0, 0.5, 0.5, 0, 0},
                            {0, 0, 0.5, -0.5, 0, 0}});

// Table 2.2 (prototype) and Table 2.4 (flight): thrusters per column +x −x +y −y +z −z.
const std::vector<std::vector<int>> kProtoForce = {{2, 12}, {1, 11}, {3, 8}, {4, 7}, {6, 10}, {5, 9}};
const std::vector<std::vector<int>> kProtoTorque = {{2, 3, 5, 7, 10, 11}, {1, 4, 6, 8, 9, 12}, {1, 4, 5, 8, 10, 12},
                                                    {2, 3, 6, 7, 9, 11}, {2, 4, 5, 8, 10, 11}, {1, 3, 6, 7, 9, 12}};
// Table 2.4's torque columns as transcribed in the reference text put thrusters 7, 8 and 12 in
// columns that contradict their torque directions in Table 2.3 (7: −y, 8: +y, 12: +x); the sets
// below follow Table 2.3, which Eq. 2.27 ("thrusters 3 and 10") also confirms.
const std::vector<std::vector<int>> kFlightForce = {{1, 2}, {7, 8}, {3, 4}, {9, 10}, {5, 6}, {11, 12}};
const std::vector<std::vector<int>> kFlightTorque = {{5, 12}, {6, 11}, {1, 8}, {2, 7}, {3, 10}, {4, 9}};

double max_abs(const Mat6& m) { return m.cwiseAbs().maxCoeff(); }

}  // namespace

TEST_CASE("moment arms are those of Section 2.3.3", "[gnc][mixing]") {
  REQUIRE(gnc::moment_arm(vehicle("prototype")) == Approx(0.080));  // r_p = 8.0 cm
  REQUIRE(gnc::moment_arm(vehicle("flight")) == Approx(0.097));     // r_f = 9.7 cm
}

TEST_CASE("prototype M⁻¹ and M equal Eqs. 2.13 and 2.14", "[gnc][mixing]") {
  const gnc::PairMixing m = gnc::pair_mixing(vehicle("prototype"));
  INFO("M^-1 =\n" << m.pair_effectiveness);
  REQUIRE(max_abs(m.pair_effectiveness - kMinvPrototype) < 1e-12);
  INFO("M =\n" << m.mixing);
  REQUIRE(max_abs(m.mixing - kMPrototype) < 1e-12);
  REQUIRE(max_abs(kMPrototype * kMinvPrototype - Mat6::Identity()) < 1e-12);  // the printed pair is consistent
}

TEST_CASE("flight M⁻¹ and M equal Eqs. 2.23 and 2.24", "[gnc][mixing]") {
  const gnc::PairMixing m = gnc::pair_mixing(vehicle("flight"));
  INFO("M^-1 =\n" << m.pair_effectiveness);
  REQUIRE(max_abs(m.pair_effectiveness - kMinvFlight) < 1e-12);
  INFO("M =\n" << m.mixing);
  REQUIRE(max_abs(m.mixing - kMFlight) < 1e-12);
}

TEST_CASE("6×12 effectiveness is r×f about the chosen centre of mass", "[gnc][mixing]") {
  const VehicleModel v = vehicle("flight");
  const Vec3 c(0.004, -0.003, 0.002);
  const double phi = 0.12;
  const Effectiveness e = gnc::effectiveness(v, phi, c);
  for (int j = 0; j < 12; ++j) {
    const Vec3 r = v.thrusters[static_cast<std::size_t>(j)].position - c;
    const Vec3 f = phi * v.thrusters[static_cast<std::size_t>(j)].direction;
    // Component form of m = r × f.
    const Vec3 m(r.y() * f.z() - r.z() * f.y(), r.z() * f.x() - r.x() * f.z(), r.x() * f.y() - r.y() * f.x());
    REQUIRE((e.col(j).head<3>() - f).norm() < 1e-15);
    REQUIRE((e.col(j).tail<3>() - m).norm() < 1e-15);
  }
  // Pair columns are exact opposites: a back-to-back pair fired together does nothing.
  for (const auto& p : v.pairs) REQUIRE((e.col(p.positive - 1) + e.col(p.negative - 1)).norm() < 1e-15);
}

TEST_CASE("pure-axis thruster sets equal Tables 2.2 and 2.4", "[gnc][mixing]") {
  const auto proto = gnc::axis_authority(vehicle("prototype"), 0.15);
  const auto flight = gnc::axis_authority(vehicle("flight"), 0.15);
  for (std::size_t k = 0; k < 6; ++k) {
    INFO("column " << k);
    REQUIRE(proto.force_thrusters[k] == kProtoForce[k]);
    REQUIRE(proto.torque_thrusters[k] == kProtoTorque[k]);
    REQUIRE(flight.force_thrusters[k] == kFlightForce[k]);
    REQUIRE(flight.torque_thrusters[k] == kFlightTorque[k]);
  }
}

TEST_CASE("axis authority: Eq. 2.27 and the corrected Eq. 2.26", "[gnc][mixing]") {
  const double phi = 0.15;
  const auto flight = gnc::axis_authority(vehicle("flight"), phi);
  const auto proto = gnc::axis_authority(vehicle("prototype"), phi);
  // Eq. 2.27: thrusters 3 and 10 at 0.15 N with r_f = 9.7 cm give 2.9 N·cm about body z.
  REQUIRE(flight.max_torque.z() == Approx(2 * phi * 0.097));
  REQUIRE(flight.max_torque.z() == Approx(0.0291).margin(5e-5));
  // Eq. 2.26 prints 1.7 N·cm, but Table 2.1 gives four of the six thrusters (2, 4, 8, 11) a z arm
  // of 8.0 cm (5 and 10 push along z): 4 φ r_p = 4.8 N·cm (erratum, docs/DESIGN.md §1).
  REQUIRE(proto.max_torque.z() == Approx(4 * phi * 0.080));
  REQUIRE(proto.max_torque.z() == Approx(0.048));
  // Section 2.3.3: "the flight and prototype configurations have identical body-axis force
  // capability": two thrusters, 2φ, on every axis.
  for (int k = 0; k < 3; ++k) {
    REQUIRE(flight.max_force[k] == Approx(2 * phi));
    REQUIRE(proto.max_force[k] == Approx(2 * phi));
    REQUIRE(flight.max_torque[k] == Approx(2 * phi * 0.097));
    REQUIRE(proto.max_torque[k] == Approx(4 * phi * 0.080));
  }
}

TEST_CASE("firing a table column at full thrust yields exactly the pure wrench", "[gnc][mixing]") {
  // Independent of the mixing code: sum the wrenches of the thrusters the reference lists.
  const double phi = 0.15;
  for (const char* name : {"flight", "prototype"}) {
    const VehicleModel v = vehicle(name);
    const auto& torque_sets = std::string(name) == "flight" ? kFlightTorque : kProtoTorque;
    const auto auth = gnc::axis_authority(v, phi);
    for (std::size_t k = 0; k < 6; ++k) {
      Vec3 f = Vec3::Zero(), m = Vec3::Zero();
      for (int id : torque_sets[k]) {
        f += phi * v.thruster(id).direction;
        m += v.thruster(id).position.cross(phi * v.thruster(id).direction);
      }
      const int axis = static_cast<int>(k / 2);
      const double sign = k % 2 ? -1.0 : 1.0;
      INFO(name << " torque column " << k);
      REQUIRE(f.norm() < 1e-12);
      for (int a = 0; a < 3; ++a)
        REQUIRE(m[a] == Approx(a == axis ? sign * auth.max_torque[axis] : 0.0).margin(1e-12));
    }
  }
}

TEST_CASE("mixing about the true centre of mass removes the undesired torque (2.3.3)", "[gnc][mixing]") {
  const VehicleModel v = vehicle("flight");
  const Vec3 com(0.003, -0.002, 0.004);
  const Vec6 wrench = (Vec6() << 0.05, -0.02, 0.03, 0.0, 0.0, 0.0).finished();  // pure force
  for (bool corrected : {false, true}) {
    const gnc::PairMixing m = gnc::pair_mixing(v, corrected ? com : Vec3::Zero());
    const ThrusterVector f = gnc::split_pairs(v, gnc::pair_forces(m, wrench));
    REQUIRE((f.array() >= 0.0).all());
    const Vec6 achieved = gnc::effectiveness(v, 1.0, com) * f;  // the plant's view: torque about the true CoM
    REQUIRE((achieved.head<3>() - wrench.head<3>()).norm() < 1e-12);
    if (corrected) {
      REQUIRE(achieved.tail<3>().norm() < 1e-12);
    } else {
      // Uncorrected: the torque is that of the force applied at the origin, −c × F.
      REQUIRE((achieved.tail<3>() - (-com).cross(wrench.head<3>())).norm() < 1e-12);
      REQUIRE(achieved.tail<3>().norm() > 1e-5);
    }
  }
}

TEST_CASE("pair forces and split: arbitrary wrenches round trip", "[gnc][mixing]") {
  for (const char* name : {"flight", "prototype"}) {
    const VehicleModel v = vehicle(name);
    const gnc::PairMixing m = gnc::pair_mixing(v);
    const Vec6 w = (Vec6() << 0.03, -0.07, 0.02, 0.004, -0.002, 0.006).finished();
    const ThrusterVector f = gnc::split_pairs(v, gnc::pair_forces(m, w));
    // Each pair fires at most one of its thrusters.
    for (const auto& p : v.pairs) REQUIRE(std::min(f[p.positive - 1], f[p.negative - 1]) == 0.0);
    REQUIRE((gnc::effectiveness(v, 1.0, Vec3::Zero()) * f - w).norm() < 1e-12);
  }
}
