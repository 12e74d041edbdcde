// The 12 steps of the PADS algorithm path (Section 3.5), one test (or more) per step. Expected
// values come from the reference's formulas written out here, plane-wave geometry, or the
// noise-free plant; step 10 (the q-method) is in test_qmethod.cpp.
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include "spheres/config/paths.hpp"

#include "../support/random.hpp"
#include "pads_harness.hpp"
#include "spheres/estimation/memoryless.hpp"
#include "spheres/estimation/thesis_steps.hpp"

using namespace spheres;
using namespace spheres::estimation;

namespace {

constexpr double kDeg = M_PI / 180.0;

struct FrameGrab : hal::HardwareListener {
  std::vector<hal::TofFrame> frames;
  void on_imu(const hal::ImuSample&) override {}
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame& f) override { frames.push_back(f); }
  void on_radio(const hal::RadioPacket&) override {}
};

// One flash from a sphere at rest at (r, q): the times of flight it measures.
hal::TofFrame frame_at(plant::PlantScenario sc, const Vec3& r, const Quaternion& q) {
  sc.spheres[0].initial.position = r;
  sc.spheres[0].initial.attitude = q;
  sc.spheres[0].initial.velocity.setZero();
  sc.spheres[0].initial.rate.setZero();
  plant::Plant p(sc);
  FrameGrab g;
  p.hardware(1).set_listener(&g);
  p.hardware(1).request_ir_flash();
  p.run_until(0.2);
  p.hardware(1).set_listener(nullptr);
  REQUIRE(g.frames.size() == 1);
  return g.frames[0];
}

// History holding one state (a sphere at rest: every reception time sees it).
StateHistory still(const Vec3& r, const Quaternion& q, hal::Micros t_us = 200000) {
  StateHistory h;
  Snapshot s;
  s.t_us = t_us;
  s.position = r;
  s.attitude = q;
  h.push(s);
  return h;
}

// Plane wave arriving along n (sensor frame, towards the beacon): r_k = c − n1 u_k − n2 v_k (Eq. 3.16).
std::array<double, kRx> plane_wave(const ReceiverFace& face, const Vec3& n, double c) {
  std::array<double, kRx> r{};
  for (std::size_t k = 0; k < face.receivers_uv.size(); ++k)
    r[k] = c - n.x() * face.receivers_uv[k].x() - n.y() * face.receivers_uv[k].y();
  return r;
}

// A point beacon at distance ρ along n from the face centre: the true, spherical wavefront.
std::array<double, kRx> spherical_wave(const ReceiverFace& face, const Vec3& n, double rho) {
  std::array<double, kRx> r{};
  for (std::size_t k = 0; k < face.receivers_uv.size(); ++k)
    r[k] = (rho * n - Vec3(face.receivers_uv[k].x(), face.receivers_uv[k].y(), 0.0)).norm();
  return r;
}

Vec3 random_direction(test::Random& rnd, double max_angle) {
  const double a = rnd.uniform(0.0, max_angle), b = rnd.uniform(0.0, 2.0 * M_PI);
  return Vec3(std::sin(a) * std::cos(b), std::sin(a) * std::sin(b), std::cos(a));
}

plant::PlantScenario exact_scenario() { return test::quiet(test::pads_scenario("pads_drift.yaml"), false); }

}  // namespace

TEST_CASE("step 1: times of flight × the speed of sound from the temperature, bad times are dropped",
          "[estimation][thesis][step1]") {
  const Testbed tb = test::pads_scenario("pads_drift.yaml").testbed;
  const double c = 331.3 * std::sqrt(1.0 + tb.temperature / 273.15);  // dry air (testbed.hpp)
  REQUIRE(tb.speed_of_sound() == Approx(c).epsilon(1e-12));
  hal::TofFrame f;
  f.flash_t_us = 123456;
  f.tof[0][1][2] = 0.004;
  f.valid[0][1] = 1U << 2;
  f.tof[3][5][0] = 0.006;
  f.valid[3][5] = 1U << 0;
  f.tof[3][5][1] = 0.007;  // not flagged valid: never read
  f.tof[1][0][0] = NAN;
  f.tof[1][0][1] = -0.001;
  f.tof[1][0][2] = INFINITY;
  f.valid[1][0] = 0b0111;
  f.tof[6][2][3] = 0.003;  // sphere 2's transmitter
  f.valid[6][2] = 1U << 3;
  RangeSet r;
  const StepCount n = tof_to_ranges(f, c, r);
  REQUIRE(n.kept == 3);
  REQUIRE(n.rejected == 3);
  REQUIRE(r.flash_t_us == 123456);
  REQUIRE(r.range[0][1][2] == Approx(0.004 * c));
  REQUIRE(r.range[3][5][0] == Approx(0.006 * c));
  REQUIRE_FALSE(r.has(3, 5, 1));
  REQUIRE(r.count(1) == 0);
  REQUIRE(r.count() == 3);
  // Only the wall beacons (the reference's transmitters):
  RangeSet b;
  REQUIRE(tof_to_ranges(f, c, b, 0, hal::kBeacons - 1).kept == 2);
  REQUIRE_FALSE(b.has(6, 2, 3));
  // Reception time: ping (flash + slot) + mean time of flight.
  const Transmitters tx = Transmitters::from_testbed(tb);
  REQUIRE(reception_time_us(r, tx, 3) == 123456 + std::llround((tb.beacons[3].ping_delay + 0.006) * 1e6));
}

TEST_CASE("step 1 with a calibrated layout: each beacon's timing offset comes off its times of flight",
          "[estimation][thesis][step1]") {
  // iss_misplaced.yaml: beacon pulses leave 12–58 µs after their slots; a time of flight measured
  // from the slot holds that latency, so range = (tof − offset) c and the reception is that late.
  const Testbed tb = load_testbed(config::resolve("testbeds", "iss_misplaced"));
  const double c = tb.speed_of_sound();
  REQUIRE(c == Approx(331.3 * std::sqrt(1.0 + 23.5 / 273.15)));
  const Transmitters tx = Transmitters::from_testbed(tb);
  hal::TofFrame f;
  f.flash_t_us = 1000000;
  for (int j = 0; j < hal::kBeacons; ++j) {
    f.tof[j][1][2] = 1.5 / c + tb.beacons[static_cast<std::size_t>(j)].timing_offset;
    f.valid[j][1] = 1U << 2;
  }
  RangeSet r;
  REQUIRE(tof_to_ranges(f, c, tx, r, 0, hal::kBeacons - 1).kept == hal::kBeacons);
  for (int j = 0; j < hal::kBeacons; ++j) {
    REQUIRE(r.range[j][1][2] == Approx(1.5).margin(1e-12));
    const double arrive = tb.beacons[static_cast<std::size_t>(j)].ping_delay + tb.beacons[static_cast<std::size_t>(j)].timing_offset + 1.5 / c;
    REQUIRE(reception_time_us(r, tx, j) == 1000000 + std::llround(arrive * 1e6));
  }
  // Without the offsets (the nominal file) the same frame reads long by offset × c: 4–20 mm.
  RangeSet n;
  tof_to_ranges(f, c, n, 0, hal::kBeacons - 1);
  REQUIRE(n.range[2][1][2] - 1.5 == Approx(tb.beacons[2].timing_offset * c).margin(1e-12));
}

TEST_CASE("step 2: the range gate keeps 20–290 cm", "[estimation][thesis][step2]") {
  RangeSet r;
  const double ranges[] = {0.1, 0.2, 1.5, 2.9, 3.0, 0.19999};
  for (int k = 0; k < 6; ++k) {
    r.range[0][k][0] = ranges[k];
    r.keep(0, k, 0);
  }
  const StepCount n = range_gate(r, 0.20, 2.90);
  REQUIRE(n.kept == 3);
  REQUIRE(n.rejected == 3);
  REQUIRE((!r.has(0, 0, 0) && r.has(0, 1, 0) && r.has(0, 2, 0) && r.has(0, 3, 0) && !r.has(0, 4, 0) && !r.has(0, 5, 0)));
}

TEST_CASE("step 3: a face needs at least three receivers", "[estimation][thesis][step3]") {
  RangeSet r;
  for (int k = 0; k < 2; ++k) r.keep(0, 0, k);
  for (int k = 0; k < 3; ++k) r.keep(0, 1, k);
  for (int k = 0; k < 4; ++k) r.keep(1, 2, k);
  r.keep(2, 3, 1);
  const StepCount n = face_receiver_gate(r, 3);
  REQUIRE(n.kept == 7);
  REQUIRE(n.rejected == 3);
  REQUIRE(r.count(0, 0) == 0);
  REQUIRE(r.count(0, 1) == 3);
  REQUIRE(r.count(1, 2) == 4);
  REQUIRE(r.count(2, 3) == 0);
}

TEST_CASE("step 4: three receivers — Eqs. 3.18–3.20 recover a plane wave's direction", "[estimation][thesis][step4]") {
  test::Random rnd(41);
  for (int trial = 0; trial < 100; ++trial) {
    const Vec3 n = random_direction(rnd, 85.0 * kDeg);
    const double u = rnd.uniform(0.02, 0.08) * (trial % 2 ? 1 : -1), v = rnd.uniform(0.02, 0.08) * (trial % 3 ? 1 : -1);
    const double ra = rnd.uniform(0.3, 2.5);
    // Eqs. 3.16–3.17: n·b + Δr_B = 0, n·c + Δr_C = 0 with b = (u, 0, 0), c = (0, v, 0).
    const DirectionFit fit = direction_three(ra, ra - n.x() * u, ra - n.y() * v, u, v);
    REQUIRE(fit.ok);
    REQUIRE((fit.n - n).norm() < 1e-9);
    REQUIRE(fit.range_at_origin == ra);
  }
  // u²v² ≥ u²Δr_C² + v²Δr_B² must hold (Eq. 3.20); at equality n3 = 0.
  REQUIRE_FALSE(direction_three(1.0, 1.04, 1.04, 0.05, 0.05).ok);
  const DirectionFit edge = direction_three(10.0, 7.0, 6.0, 5.0, 5.0);  // (3/5)² + (4/5)² = 1, exact in binary
  REQUIRE(edge.ok);
  REQUIRE(edge.n.z() == Approx(0.0).margin(1e-7));
  REQUIRE_FALSE(direction_three(1.0, NAN, 1.0, 0.05, 0.05).ok);
  REQUIRE_FALSE(direction_three(1.0, 1.0, 1.0, 0.0, 0.05).ok);

  // Any three of the flight face's four receivers form a right angle: each triple is Eq. 3.18–3.20,
  // applied by face_direction to the real (spherical) wavefront of a beacon at distance ρ.
  const VehicleModel v = exact_scenario().spheres[0].vehicle;
  const ReceiverFace& face = v.faces[2];
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 n = random_direction(rnd, 70.0 * kDeg);
    const double rho = rnd.uniform(0.4, 2.8);
    const auto ranges = spherical_wave(face, n, rho);
    for (int m : {0b0111, 0b1011, 0b1101, 0b1110}) {
      const auto mask = static_cast<std::uint8_t>(m);
      const DirectionFit fit = face_direction(face, ranges, mask, 0.01);
      REQUIRE(fit.ok);
      // The plane-wave model, corrected once for the wavefront's curvature: third-order residue.
      REQUIRE(std::acos(std::min(1.0, fit.n.dot(n))) < 0.1 * kDeg);  // uncorrected: up to ~0.6°
      REQUIRE(fit.range_at_origin == Approx(rho).margin(2e-5));
    }
    REQUIRE_FALSE(face_direction(face, ranges, 0b0011, 0.01).ok);
  }
}

TEST_CASE("step 4: four receivers — least squares, and an echo is rejected", "[estimation][thesis][step4]") {
  const VehicleModel v = exact_scenario().spheres[0].vehicle;
  const ReceiverFace& face = v.faces[0];
  test::Random rnd(42);
  double sum_err3 = 0.0, sum_err4 = 0.0;
  for (int trial = 0; trial < 400; ++trial) {
    const Vec3 n = random_direction(rnd, 60.0 * kDeg);
    // Least squares for (c, n1, n2) on a plane wave is exact ...
    auto ranges = plane_wave(face, n, 1.7);
    std::array<Eigen::Vector2d, 4> uv;
    for (std::size_t k = 0; k < 4; ++k) uv[k] = face.receivers_uv[k];
    const DirectionFit exact = direction_least_squares(ranges.data(), uv.data(), 4);
    REQUIRE(exact.ok);
    REQUIRE((exact.n - n).norm() < 1e-9);
    REQUIRE(exact.residual < 1e-12);
    REQUIRE(exact.range_at_origin == Approx(1.7).epsilon(1e-12));
    // ... and face_direction, corrected for the wavefront's curvature, is all but exact on a real one.
    const DirectionFit sph = face_direction(face, spherical_wave(face, n, 1.7), 0b1111, 0.01);
    REQUIRE(sph.ok);
    REQUIRE(std::acos(std::min(1.0, sph.n.dot(n))) < 0.02 * kDeg);
    REQUIRE(sph.residual < 2e-6);
    REQUIRE(sph.range_at_origin == Approx(1.7).margin(2e-6));
    // With 2 mm noise the redundant fourth receiver makes the vector better than three alone.
    ranges = spherical_wave(face, n, 1.7);
    for (auto& x : ranges) x += 0.002 * rnd.uniform(-1.7, 1.7);
    const DirectionFit f4 = face_direction(face, ranges, 0b1111, 0.01), f3 = face_direction(face, ranges, 0b0111, 0.01);
    if (f4.ok && f3.ok) {
      sum_err4 += std::acos(std::min(1.0, f4.n.dot(n)));
      sum_err3 += std::acos(std::min(1.0, f3.n.dot(n)));
    }
    // An echo on one receiver (≥ 20 cm extra path, Section 3.2.2) breaks the plane fit.
    auto echoed = spherical_wave(face, n, 1.7);
    echoed[static_cast<std::size_t>(trial % 4)] += rnd.uniform(0.2, 1.5);
    REQUIRE_FALSE(face_direction(face, echoed, 0b1111, 0.01).ok);
  }
  REQUIRE(sum_err4 < 0.85 * sum_err3);
}

TEST_CASE("step 4: body vectors μ = Γ n point from each face to the beacon (noise-free plant)",
          "[estimation][thesis][step4]") {
  const auto sc = exact_scenario();
  const VehicleModel& v = sc.spheres[0].vehicle;
  const Vec3 r(1.1, 0.9, 1.05);
  const Quaternion q = from_axis_angle(Vec3(1, -2, 0.5), 1.1);
  const hal::TofFrame f = frame_at(sc, r, q);
  RangeSet ranges;
  tof_to_ranges(f, sc.testbed.speed_of_sound(), ranges, 0, 4);
  face_receiver_gate(ranges, 3);
  FacePairs pairs;
  const StepCount n = body_direction_vectors(ranges, v, 0.01, pairs);
  REQUIRE(pairs.count() >= 6);
  REQUIRE(n.rejected == 0);
  for (int t = 0; t < 5; ++t)
    for (int i = 0; i < 6; ++i) {
      const FacePair& p = pairs.pair[t][i];
      if (!p.valid) continue;
      const Vec3 s = v.faces[static_cast<std::size_t>(i)].center;
      const Vec3 d = sc.testbed.beacons[static_cast<std::size_t>(t)].position - r - theta(q).transpose() * s;
      const Vec3 mu_true = theta(q) * d.normalized();  // body frame, face centre → beacon
      INFO("beacon " << t + 1 << " face " << i);
      REQUIRE(std::acos(std::min(1.0, p.mu.dot(mu_true))) < 0.3 * kDeg);  // plane-wave approximation only
      REQUIRE(p.center_range == Approx(d.norm()).margin(1e-4));
      REQUIRE((v.faces[static_cast<std::size_t>(i)].gamma * p.n - p.mu).norm() < 1e-15);
    }
}

TEST_CASE("step 5: receiver angle φ = arccos(n_w) ≤ 60° (Eqs. 3.23–3.24)", "[estimation][thesis][step5]") {
  RangeSet r;
  FacePairs pairs;
  const double angles[] = {10.0, 59.5, 60.5, 80.0};
  for (int k = 0; k < 4; ++k) {
    FacePair& p = pairs.pair[1][k];
    p.valid = true;
    p.n = Vec3(std::sin(angles[k] * kDeg), 0.0, std::cos(angles[k] * kDeg));
    for (int h = 0; h < 4; ++h) r.keep(1, k, h);
  }
  const StepCount n = receiver_angle_gate(r, pairs, 60.0 * kDeg);
  REQUIRE(n.kept == 8);
  REQUIRE(n.rejected == 8);
  REQUIRE(pairs.pair[1][0].valid);
  REQUIRE(pairs.pair[1][1].valid);
  REQUIRE_FALSE(pairs.pair[1][2].valid);
  REQUIRE(r.count(1, 2) == 0);
  REQUIRE(pairs.pair[1][1].phi == Approx(59.5 * kDeg));
}

TEST_CASE("step 6: ranges far from the expected range are dropped and the face refitted", "[estimation][thesis][step6]") {
  const auto sc = exact_scenario();
  const VehicleModel& v = sc.spheres[0].vehicle;
  const Transmitters tx = Transmitters::from_testbed(sc.testbed);
  const Vec3 r(1.0, 1.1, 0.9);
  const Quaternion q = from_axis_angle(Vec3(0.2, 1, 0.1), 0.8);
  hal::TofFrame f = frame_at(sc, r, q);
  RangeSet ranges;
  tof_to_ranges(f, sc.testbed.speed_of_sound(), ranges, 0, 4);
  face_receiver_gate(ranges, 3);
  FacePairs pairs;
  body_direction_vectors(ranges, v, 0.01, pairs);
  // Two faces of some beacon: one gets one bad range, the other two.
  int t = -1, f1 = -1, f2 = -1;
  for (int j = 0; j < 5 && f2 < 0; ++j) {
    f1 = f2 = -1;
    for (int i = 0; i < 6; ++i)
      if (ranges.count(j, i) == 4) (f1 < 0 ? f1 : f2) = i;
    if (f2 >= 0) t = j;
  }
  REQUIRE(t >= 0);
  const Vec3 n_before = pairs.pair[t][f1].n;
  ranges.range[t][f1][0] += 0.15;
  ranges.range[t][f2][1] -= 0.12;
  ranges.range[t][f2][3] += 0.5;
  const int before = ranges.count();
  EpochPoses poses;
  epoch_poses(ranges, tx, still(r, q), 200000, poses);
  const StepCount n = expected_range_gate(ranges, pairs, v, tx, poses, 0.10, 3, 0.01);
  REQUIRE(n.rejected == 3 + 2);  // three out of tolerance, then face f2 is left with two receivers
  REQUIRE(ranges.count() == before - 5);
  REQUIRE(pairs.pair[t][f1].valid);
  REQUIRE_FALSE(ranges.has(t, f1, 0));
  REQUIRE((pairs.pair[t][f1].n - n_before).norm() < 0.01);  // refitted from the three left (Eq. 3.18–3.20)
  REQUIRE_FALSE(pairs.pair[t][f2].valid);
  REQUIRE(ranges.count(t, f2) == 0);
}

TEST_CASE("step 7: rough memoryless position from body vectors, whatever the attitude estimate",
          "[estimation][thesis][step7]") {
  const auto sc = exact_scenario();
  const VehicleModel& v = sc.spheres[0].vehicle;
  const Transmitters tx = Transmitters::from_testbed(sc.testbed);
  test::Random rnd(43);
  for (int trial = 0; trial < 6; ++trial) {
    const Vec3 r(rnd.uniform(0.6, 1.4), rnd.uniform(0.6, 1.4), rnd.uniform(0.6, 1.4));
    const Quaternion q = rnd.unit_quaternion();
    const hal::TofFrame f = frame_at(sc, r, q);
    RangeSet ranges;
    tof_to_ranges(f, sc.testbed.speed_of_sound(), ranges, 0, 4);
    face_receiver_gate(ranges, 3);
    FacePairs pairs;
    body_direction_vectors(ranges, v, 0.01, pairs);
    if (pairs.beacons() < 3) continue;
    // The estimate's attitude and position are wrong: the rough position does not care.
    EpochPoses a, b;
    epoch_poses(ranges, tx, still(Vec3(1, 1, 1), Quaternion::identity()), 200000, a);
    epoch_poses(ranges, tx, still(Vec3(0.5, 1.5, 1.2), rnd.unit_quaternion()), 200000, b);
    const RoughPosition ra = rough_position(pairs, v, tx, a, Vec3::Zero(), Vec3(1, 1, 1));
    const RoughPosition rb = rough_position(pairs, v, tx, b, Vec3::Zero(), Vec3(0.5, 1.5, 1.2));
    INFO("trial " << trial << ": " << pairs.beacons() << " beacons");
    REQUIRE(ra.ok);
    REQUIRE((ra.r - r).norm() < 2e-3);  // plane-wave direction vectors: a few tenths of a degree
    REQUIRE((ra.r - rb.r).norm() < 1e-6);
    // With two beacons there is no fix.
    FacePairs two = pairs;
    int kept = 0;
    for (int t = 0; t < 5; ++t) {
      bool any = false;
      for (int i = 0; i < 6; ++i) any = any || two.pair[t][i].valid;
      if (any && ++kept > 2)
        for (int i = 0; i < 6; ++i) two.pair[t][i].valid = false;
    }
    REQUIRE_FALSE(rough_position(two, v, tx, a, Vec3::Zero(), Vec3(1, 1, 1)).ok);
  }
}

TEST_CASE("step 7: jump check against the previous rough estimate", "[estimation][thesis][step7]") {
  const Vec3 a(1, 1, 1);
  REQUIRE(jump_check(a, a + Vec3(0.05, 0, 0), 0.0, 0.10, 0.2));
  REQUIRE_FALSE(jump_check(a, a + Vec3(0.11, 0, 0), 0.0, 0.10, 0.2));
  REQUIRE(jump_check(a, a + Vec3(0.29, 0, 0), 1.0, 0.10, 0.2));   // 0.10 + 0.2 · 1 s
  REQUIRE_FALSE(jump_check(a, a + Vec3(0.31, 0, 0), 1.0, 0.10, 0.2));
  REQUIRE_FALSE(jump_check(a, Vec3(NAN, 1, 1), 1.0, 0.10, 0.2));
}

TEST_CASE("step 8: global vectors ν = (t − r − Θᵀ s) / |…| (Eqs. 3.21–3.22)", "[estimation][thesis][step8]") {
  const auto sc = exact_scenario();
  const VehicleModel& v = sc.spheres[0].vehicle;
  const Transmitters tx = Transmitters::from_testbed(sc.testbed);
  test::Random rnd(44);
  FacePairs pairs;
  for (int t = 0; t < 5; ++t)
    for (int i = 0; i < 6; ++i) pairs.pair[t][i].valid = (t + i) % 2 == 0;
  EpochPoses poses;
  poses.now_us = 1000000;
  for (int t = 0; t < kTx; ++t) {
    poses.pose[t].attitude = rnd.unit_quaternion();
    poses.age[t] = 0.01 * t;
  }
  const Vec3 r(0.9, 1.2, 1.0), vel(0.03, -0.02, 0.01);
  const Quaternion dg = from_axis_angle(Vec3(0, 0, 1), 0.2);
  global_vectors(pairs, v, tx, poses, r, vel, dg);
  for (int t = 0; t < 5; ++t)
    for (int i = 0; i < 6; ++i) {
      const FacePair& p = pairs.pair[t][i];
      REQUIRE(p.valid == ((t + i) % 2 == 0));
      if (!p.valid) continue;
      // The pair's reception: position r − v·age, attitude q_t * dg.
      const Mat3 Th = theta(compose(poses.pose[t].attitude, dg));
      const Vec3 vij = sc.testbed.beacons[static_cast<std::size_t>(t)].position - (r - vel * poses.age[t]) -
                       Th.transpose() * v.faces[static_cast<std::size_t>(i)].center;
      REQUIRE((p.v - vij).norm() < 1e-12);
      REQUIRE(p.distance == Approx(vij.norm()));
      REQUIRE((p.nu - vij / vij.norm()).norm() < 1e-12);
    }
}

TEST_CASE("step 9: transmitter angle ψ = arccos(−νᵀτ) < 45° (Eq. 3.25)", "[estimation][thesis][step9]") {
  const auto sc = exact_scenario();
  const Transmitters tx = Transmitters::from_testbed(sc.testbed);
  const Vec3 tau = tx.pointing[3];
  const Vec3 side = tau.unitOrthogonal();
  RangeSet r;
  FacePairs pairs;
  const double angles[] = {5.0, 44.5, 45.0, 70.0};
  for (int k = 0; k < 4; ++k) {
    FacePair& p = pairs.pair[3][k];
    p.valid = true;
    // ν points from the face to the beacon, so −ν is along τ at ψ = 0.
    p.nu = -(std::cos(angles[k] * kDeg) * tau + std::sin(angles[k] * kDeg) * side);
    for (int h = 0; h < 3; ++h) r.keep(3, k, h);
  }
  const StepCount n = transmitter_angle_gate(r, pairs, tx, 45.0 * kDeg);
  REQUIRE(n.kept == 6);
  REQUIRE(n.rejected == 6);
  REQUIRE(pairs.pair[3][1].valid);
  REQUIRE(pairs.pair[3][1].psi == Approx(44.5 * kDeg));
  REQUIRE_FALSE(pairs.pair[3][2].valid);  // strictly less than 45°
  REQUIRE(r.count(3, 3) == 0);
}

TEST_CASE("steps 1–10 on a noise-free plant frame: the memoryless attitude from any initial guess",
          "[estimation][thesis][step10]") {
  const auto sc = exact_scenario();
  const VehicleModel& v = sc.spheres[0].vehicle;
  MemorylessSolver solver(default_pads_config().logic, v, sc.testbed);
  test::Random rnd(45);
  for (int trial = 0; trial < 5; ++trial) {
    const Vec3 r(rnd.uniform(0.7, 1.3), rnd.uniform(0.7, 1.3), rnd.uniform(0.7, 1.3));
    const Quaternion q = rnd.unit_quaternion();
    const hal::TofFrame f = frame_at(sc, r, q);
    // Not acquired: the estimate is the volume centre with the identity attitude (steps 8–10 iterate).
    const auto& res = solver.run(f, still(Vec3(1, 1, 1), Quaternion::identity()), false);
    if (res.rough.beacons < 3) continue;
    INFO("trial " << trial);
    REQUIRE(res.rough.ok);
    REQUIRE(res.attitude.ok);
    REQUIRE((res.rough.r - r).norm() < 2e-3);
    REQUIRE(rotation_angle(attitude_error(q, res.attitude.q)) < 0.3 * kDeg);
    REQUIRE(res.vectors >= 4);
    // Acquired, with the truth as estimate: the same answer in one pass, and step 6 keeps everything.
    solver.reset_jump_reference();
    const auto& again = solver.run(f, still(r, q), true);
    REQUIRE(again.attitude.ok);
    REQUIRE(rotation_angle(attitude_error(q, again.attitude.q)) < 0.3 * kDeg);
  }
}

TEST_CASE("step 10: vectors from each beacon's reception time are rotated to the update time",
          "[estimation][thesis][step10]") {
  // A sphere spinning at 10°/s: the five beacons' pulses arrive up to 60 ms apart (Fig. 3-2).
  test::Random rnd(48);
  const Vec3 w(0.05, -0.1, 0.17);
  const Quaternion q_now = rnd.unit_quaternion();
  EpochPoses poses;
  FacePairs pairs;
  for (int t = 0; t < 5; ++t) {
    poses.age[t] = 0.085 - 0.012 * t;
    // Attitude at reception: q(t) = q_Δ(−ω·age) * q_now (the body turned by ω·age since).
    poses.pose[t].attitude = compose(from_axis_angle(w, -w.norm() * poses.age[t]), q_now);
    for (int i = 0; i < 2; ++i) {
      FacePair& p = pairs.pair[t][i];
      p.valid = true;
      p.nu = rnd.vec3(1.0).normalized();
      p.mu = theta(poses.pose[t].attitude) * p.nu;  // measured in the body frame of that moment
    }
  }
  const QMethodResult r = pair_attitude(pairs, poses, q_now, 0.02);
  REQUIRE(r.ok);
  REQUIRE(rotation_angle(attitude_error(q_now, r.q)) < 1e-9);
  // Without the rotation to a common time the answer would be off by a good part of ω·age.
  EpochPoses same = poses;
  for (int t = 0; t < kTx; ++t) same.pose[t].attitude = q_now;
  REQUIRE(rotation_angle(attitude_error(q_now, pair_attitude(pairs, same, q_now, 0.02).q)) > 0.1 * kDeg);
}

TEST_CASE("step 11: the table's bias b(φ, ψ, |v|) is subtracted from each range of a pair", "[estimation][thesis][step11]") {
  const BiasTable table({0.0, 1.5}, {0.0, 1.5}, {0.0, 4.0}, {0.0, 0.004, 0.01, 0.014, 0.002, 0.006, 0.012, 0.016});
  RangeSet r;
  FacePairs pairs;
  FacePair& p = pairs.pair[2][4];
  p.valid = true;
  p.phi = 0.75;
  p.psi = 0.3;
  p.distance = 2.0;
  for (int h = 0; h < 4; ++h) {
    r.range[2][4][h] = 1.0 + 0.01 * h;
    r.keep(2, 4, h);
  }
  r.range[1][1][0] = 1.0;  // a pair that is not valid: untouched
  r.keep(1, 1, 0);
  // Values [φ][ψ][ρ]: b = 0.002 φ/1.5 + 0.01 ψ/1.5 + 0.004 ρ/4, multilinear, so trilinear is exact.
  const double b = 0.002 * 0.75 / 1.5 + 0.01 * 0.3 / 1.5 + 0.004 * 2.0 / 4.0;
  REQUIRE(table(0.75, 0.3, 2.0) == Approx(b));
  bias_correction(r, pairs, table);
  for (int h = 0; h < 4; ++h) REQUIRE(r.range[2][4][h] == Approx(1.0 + 0.01 * h - b));
  REQUIRE(r.range[1][1][0] == 1.0);
}

TEST_CASE("step 12: H rows are Eqs. 3.62–3.65, the gradient of Eq. 3.61", "[estimation][thesis][step12]") {
  test::Random rnd(46);
  for (int trial = 0; trial < 100; ++trial) {
    const Quaternion q = rnd.unit_quaternion();
    const double q1 = q.q1(), q2 = q.q2(), q3 = q.q3(), q4 = q.q4();
    const Vec3 r = rnd.vec3(1.0) + Vec3(1, 1, 1), s = rnd.vec3(0.1), t = rnd.vec3(2.0);
    // Eqs. 3.62–3.64 as printed.
    const double bx = (q1 * q1 - q2 * q2 - q3 * q3 + q4 * q4) * s.x() + 2 * (q1 * q2 - q3 * q4) * s.y() +
                      2 * (q1 * q3 + q2 * q4) * s.z() - t.x() + r.x();
    const double by = 2 * (q1 * q2 + q3 * q4) * s.x() + (-q1 * q1 + q2 * q2 - q3 * q3 + q4 * q4) * s.y() +
                      2 * (q2 * q3 - q1 * q4) * s.z() - t.y() + r.y();
    const double bz = 2 * (q1 * q3 - q2 * q4) * s.x() + 2 * (q2 * q3 + q1 * q4) * s.y() +
                      (-q1 * q1 - q2 * q2 + q3 * q3 + q4 * q4) * s.z() - t.z() + r.z();
    const double xi = bx * bx + by * by + bz * bz;  // Eq. 3.65
    const Vec3 printed = Vec3(bx, by, bz) / std::sqrt(xi);
    const Vec3 h = range_gradient(r, q, s, t);
    REQUIRE((h - printed).norm() < 1e-12);
    REQUIRE(expected_range(r, q, s, t) == Approx(std::sqrt(xi)));  // Eq. 3.61
    for (int k = 0; k < 3; ++k) {
      const double e = 1e-6;
      const Vec3 d = Vec3::Unit(k) * e;
      REQUIRE(h[k] == Approx((expected_range(r + d, q, s, t) - expected_range(r - d, q, s, t)) / (2 * e)).margin(1e-8));
    }
  }
}

TEST_CASE("step 12: measurements are ordered by beacon, then face, then receiver", "[estimation][thesis][step12]") {
  RangeSet r;
  FacePairs pairs;
  const int entries[][3] = {{4, 0, 3}, {0, 5, 1}, {0, 5, 0}, {2, 1, 2}, {0, 2, 3}, {2, 0, 0}, {3, 3, 3}};
  for (const auto& e : entries) {
    r.keep(e[0], e[1], e[2]);
    r.range[e[0]][e[1]][e[2]] = 0.1 * e[0] + 0.01 * e[1] + 0.001 * e[2];
    pairs.pair[e[0]][e[1]].valid = e[0] != 3;  // beacon 4's pair is not valid
  }
  MeasurementList m;
  order_measurements(r, pairs, m);
  REQUIRE(m.size == 6);
  const int expected[][3] = {{0, 2, 3}, {0, 5, 0}, {0, 5, 1}, {2, 0, 0}, {2, 1, 2}, {4, 0, 3}};
  for (int i = 0; i < 6; ++i) {
    const auto& x = m.m[static_cast<std::size_t>(i)];
    REQUIRE(x.tx == expected[i][0]);
    REQUIRE(x.face == expected[i][1]);
    REQUIRE(x.rx == expected[i][2]);
    REQUIRE(x.z == Approx(0.1 * x.tx + 0.01 * x.face + 0.001 * x.rx));
  }
}

namespace {

// Eqs. 3.37–3.39 dense, with an explicit M×M inverse: K = P Hᵀ (H P Hᵀ + R)⁻¹, x⁺ = x + K (z − h),
// P⁺ = (I − K H) P — the textbook form the O(M) update must equal.
void dense_ekf_update(const MeasurementList& meas, const VehicleModel& v, const Transmitters& tx, const EpochPoses& poses,
                      double R, Vec6& x, Mat6& P) {
  const int M = meas.size;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(M, 6);
  Eigen::VectorXd y(M);
  for (int k = 0; k < M; ++k) {
    const auto& m = meas.m[static_cast<std::size_t>(k)];
    const Snapshot& pose = poses.pose[m.tx];
    H.row(k).head<3>() = range_gradient(pose.position, pose.attitude, receiver_body(v, m.face, m.rx), tx.position[m.tx]).transpose();
    y[k] = m.z - expected_range(pose.position, pose.attitude, receiver_body(v, m.face, m.rx), tx.position[m.tx]);
  }
  const Eigen::MatrixXd S = H * P * H.transpose() + R * Eigen::MatrixXd::Identity(M, M);
  const Eigen::MatrixXd K = P * H.transpose() * S.inverse();
  x = x + K * y;
  P = (Mat6::Identity() - K * H) * P;
}

}  // namespace

TEST_CASE("step 12: the EKF update is Eqs. 3.37–3.39 with R = r·I (Eq. 3.70)", "[estimation][thesis][step12]") {
  const auto sc = exact_scenario();
  const VehicleModel& v = sc.spheres[0].vehicle;
  const Transmitters tx = Transmitters::from_testbed(sc.testbed);
  test::Random rnd(47);
  EpochPoses poses;
  const Vec3 r(1.05, 0.95, 1.0), vel(0.02, 0.0, -0.01);
  const Quaternion q = rnd.unit_quaternion();
  for (int t = 0; t < kTx; ++t) {
    poses.age[t] = 0.01 * t;
    poses.pose[t].position = r - vel * poses.age[t];
    poses.pose[t].attitude = q;
  }
  MeasurementList meas;
  for (int t = 0; t < 5; ++t)
    for (int i = 0; i < 6; i += 2)
      for (int h = 0; h < 4; ++h) {
        RangeMeasurement& m = meas.m[static_cast<std::size_t>(meas.size++)];
        m.tx = static_cast<std::int8_t>(t);
        m.face = static_cast<std::int8_t>(i);
        m.rx = static_cast<std::int8_t>(h);
        m.z = expected_range(poses.pose[t].position + Vec3(0.003, -0.002, 0.001), q, receiver_body(v, i, h), tx.position[t]) +
              rnd.uniform(-0.002, 0.002);
      }
  Mat6 A;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) A(i, j) = rnd.uniform(-1.0, 1.0);
  const Mat6 P0 = A * A.transpose() * 1e-5 + 1e-5 * Mat6::Identity();
  Vec6 x0;
  x0 << r, vel;
  const double R = 2.5e-3;
  Vec6 x_expected = x0;
  Mat6 P_expected = P0;
  dense_ekf_update(meas, v, tx, poses, R, x_expected, P_expected);

  Vec6 x = x0;
  Mat6 P = P0;
  REQUIRE(ekf_position_update(x, P, meas, v, tx, poses, R));
  REQUIRE((x - x_expected).norm() < 1e-12);
  REQUIRE((P - P_expected).norm() < 1e-12 * P0.norm() + 1e-15);
  // The update moves the position towards the offset the ranges were made with.
  REQUIRE((x.head<3>() - r - Vec3(0.003, -0.002, 0.001)).norm() < (Vec3(0.003, -0.002, 0.001)).norm());
  // No measurement, or a range variance that is not positive (R = r·I not positive definite):
  // nothing changes.
  MeasurementList none;
  Vec6 x2 = x0;
  Mat6 P2 = P0;
  REQUIRE_FALSE(ekf_position_update(x2, P2, none, v, tx, poses, R));
  for (const double bad : {-1.0, 0.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()})
    REQUIRE_FALSE(ekf_position_update(x2, P2, meas, v, tx, poses, bad));
  REQUIRE(x2 == x0);
  REQUIRE(P2 == P0);
}

TEST_CASE("step 12: the EKF update equals the dense form for any number of ranges, poses and order", "[estimation][thesis][step12]") {
  // Each transmitter's reception pose has its own attitude and position, the measurements come in
  // a shuffled order (not by beacon), and M runs from 1 (one range: a rank-one update) to all 96.
  const auto sc = exact_scenario();
  const VehicleModel& v = sc.spheres[0].vehicle;
  const Transmitters tx = Transmitters::from_testbed(sc.testbed);
  test::Random rnd(83);
  EpochPoses poses;
  for (int t = 0; t < kTx; ++t) {
    poses.pose[t].position = Vec3(1.0, 1.0, 1.0) + Vec3(rnd.uniform(-0.3, 0.3), rnd.uniform(-0.3, 0.3), rnd.uniform(-0.3, 0.3));
    poses.pose[t].attitude = rnd.unit_quaternion();
  }
  std::vector<RangeMeasurement> all;
  for (int t = 0; t < 4; ++t)
    for (int f = 0; f < kFaces; ++f)
      for (int h = 0; h < kRx; ++h) {
        RangeMeasurement m;
        m.tx = static_cast<std::int8_t>(t);
        m.face = static_cast<std::int8_t>(f);
        m.rx = static_cast<std::int8_t>(h);
        m.z = expected_range(poses.pose[t].position, poses.pose[t].attitude, receiver_body(v, f, h), tx.position[t]) +
              rnd.uniform(-0.01, 0.01);
        all.push_back(m);
      }
  for (std::size_t i = all.size() - 1; i > 0; --i)  // Fisher–Yates with the test's own stream
    std::swap(all[i], all[static_cast<std::size_t>(rnd.uniform(0.0, 1.0) * static_cast<double>(i + 1)) % (i + 1)]);
  Mat6 A;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) A(i, j) = rnd.uniform(-1.0, 1.0);
  const Mat6 P0 = A * A.transpose() * 1e-4 + 1e-6 * Mat6::Identity();
  Vec6 x0;
  x0 << 1.0, 1.0, 1.0, 0.01, -0.02, 0.005;
  for (const int M : {1, 2, 3, 7, 40, static_cast<int>(all.size())}) {
    for (const double R : {1e-6, 2.5e-3, 1.0}) {
      MeasurementList meas;
      for (int k = 0; k < M; ++k) meas.m[static_cast<std::size_t>(meas.size++)] = all[static_cast<std::size_t>(k)];
      Vec6 x_expected = x0;
      Mat6 P_expected = P0;
      dense_ekf_update(meas, v, tx, poses, R, x_expected, P_expected);
      Vec6 x = x0;
      Mat6 P = P0;
      INFO("M = " << M << ", R = " << R);
      REQUIRE(ekf_position_update(x, P, meas, v, tx, poses, R));
      CHECK((x - x_expected).norm() < 1e-10 * (x0.norm() + 1.0));
      CHECK((P - P_expected).norm() < 1e-9 * P0.norm());
      CHECK((P - P.transpose()).norm() == 0.0);
      // The update shrinks the position covariance (information can only be added).
      CHECK(P.topLeftCorner<3, 3>().trace() < P0.topLeftCorner<3, 3>().trace());
    }
  }
}
