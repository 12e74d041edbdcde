// Both PADS filters end to end against the plant: acquisition from a rough,
// truth-independent start, tracking, the MEKF's bias estimation, its χ² gates and inter-sphere
// ranges, covariance health over long runs, and the 1-g lab table.
#include <cmath>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "pads_harness.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/estimation/mekf.hpp"
#include "spheres/estimation/thesis_filter.hpp"

using namespace spheres;
using estimation::FilterKind;
using test::ErrorSample;

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Run {
  std::vector<test::ErrorSample> errors;
  std::vector<estimation::UpdateReport> reports;
};

Run fly(FilterKind kind, const plant::PlantScenario& sc, double seconds, double hz,
        const std::function<void(test::PadsHarness&, estimation::Estimator&)>& setup = nullptr,
        estimation::PadsConfig cfg = estimation::PadsConfig{}, bool use_cfg = false) {
  plant::Plant p(sc);
  if (!use_cfg) cfg = test::pads_config(kind);
  cfg.filter = kind;
  auto est = estimation::make_estimator(cfg, sc.spheres[0].vehicle, sc.testbed, sc.spheres[0].id);
  est->initialize(test::rough_start(sc.testbed), 0);
  test::PadsHarness h(p, *est, sc.spheres[0].id);
  if (setup) setup(h, *est);
  h.run(seconds, hz);
  return {h.errors, h.reports};
}

bool spd(const Eigen::MatrixXd& P) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(P);
  return eig.info() == Eigen::Success && eig.eigenvalues().minCoeff() > 0.0;
}

}  // namespace

TEST_CASE("both filters acquire from a rough start and track a noise-free drifting, spinning sphere",
          "[estimation][filters]") {
  const auto sc = test::quiet(test::pads_scenario("pads_drift.yaml"));  // ultrasound bias kept: step 11 removes it
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    const Run r = fly(kind, sc, 20.0, 2.0);
    INFO(estimation::filter_name(kind));
    REQUIRE(r.reports.front().status == estimation::UpdateStatus::Acquired);
    REQUIRE(r.reports.front().accepted);
    int accepted = 0;
    for (const auto& rep : r.reports) accepted += rep.accepted ? 1 : 0;
    REQUIRE(accepted == static_cast<int>(r.reports.size()));
    // The thesis filter learns the 2 cm/s drift slowly (its Q = I cm of Eq. 3.57): judge it after 6 s.
    const double pos = test::rms(r.errors, 6.0, 20.0, &ErrorSample::position);
    const double att = test::rms(r.errors, 6.0, 20.0, &ErrorSample::attitude);
    INFO("position RMS " << pos << " m, attitude RMS " << att / kDeg << " deg");
    // What is left without noise: for the thesis, the direction vectors see the part of the
    // (φ, ψ, range) bias that is not common to a face's receivers (φ differs by ~2° across a face:
    // ~0.5 mm at 60°, a few tenths of a degree); for the mekf, the table's interpolation only.
    if (kind == FilterKind::Thesis) {
      REQUIRE(pos < 1e-3);
      REQUIRE(att < 0.5 * kDeg);
    } else {
      REQUIRE(pos < 2e-4);
      REQUIRE(att < 0.05 * kDeg);
    }
  }
}

TEST_CASE("with the plant's noise the mekf beats the thesis filter", "[estimation][filters]") {
  const auto sc = test::pads_scenario("pads_drift.yaml");
  const Run th = fly(FilterKind::Thesis, sc, 30.0, 2.0), mk = fly(FilterKind::Mekf, sc, 30.0, 2.0);
  const double th_pos = test::rms(th.errors, 5.0, 30.0, &ErrorSample::position);
  const double mk_pos = test::rms(mk.errors, 5.0, 30.0, &ErrorSample::position);
  const double th_att = test::rms(th.errors, 5.0, 30.0, &ErrorSample::attitude);
  const double mk_att = test::rms(mk.errors, 5.0, 30.0, &ErrorSample::attitude);
  INFO("thesis " << th_pos * 1e3 << " mm " << th_att / kDeg << " deg; mekf " << mk_pos * 1e3 << " mm " << mk_att / kDeg
                 << " deg");
  REQUIRE(mk_pos < 0.6 * th_pos);
  REQUIRE(mk_att < 0.6 * th_att);
  REQUIRE(mk_pos < 3e-3);
  REQUIRE(mk_att < 0.5 * kDeg);
}

TEST_CASE("mekf covariance stays symmetric positive definite over a long run", "[estimation][filters][mekf]") {
  auto sc = test::pads_scenario("pads_drift.yaml");
  sc.spheres[0].initial.position = Vec3(1.0, 1.0, 1.0);
  sc.spheres[0].initial.velocity.setZero();  // spinning in place: 10 minutes fit in the volume
  int checked = 0, failures = 0;
  double worst_asym = 0.0;
  const Run r = fly(FilterKind::Mekf, sc, 600.0, 8.0, [&](test::PadsHarness& h, estimation::Estimator& e) {
    auto* m = dynamic_cast<estimation::Mekf*>(&e);
    REQUIRE(m != nullptr);
    auto check = [m, &checked, &failures, &worst_asym] {
      const estimation::MekfMatrix& P = m->covariance();
      worst_asym = std::max(worst_asym, (P - P.transpose()).cwiseAbs().maxCoeff() / P.cwiseAbs().maxCoeff());
      if (!P.allFinite() || !spd(P)) ++failures;
      ++checked;
    };
    h.after_update = [check](const estimation::UpdateReport&) { check(); };
    h.drop_imu = [check](double t) {  // also after propagation, every 0.5 s
      if (std::fmod(t, 0.5) < 0.005) check();
      return false;
    };
  });
  REQUIRE(checked >= 5900);
  REQUIRE(failures == 0);
  REQUIRE(worst_asym <= 1e-12);
  // And the filter is still healthy at the end.
  REQUIRE(test::rms(r.errors, 590.0, 600.0, &ErrorSample::position) < 3e-3);
  REQUIRE(test::rms(r.errors, 590.0, 600.0, &ErrorSample::attitude) < 0.5 * kDeg);
}

TEST_CASE("thesis covariance stays symmetric positive definite over a long run", "[estimation][filters][thesis]") {
  auto sc = test::pads_scenario("pads_drift.yaml");
  sc.spheres[0].initial.position = Vec3(1.0, 1.0, 1.0);
  sc.spheres[0].initial.velocity.setZero();
  int failures = 0, checked = 0;
  fly(FilterKind::Thesis, sc, 300.0, 8.0, [&](test::PadsHarness& h, estimation::Estimator& e) {
    auto* t = dynamic_cast<estimation::ThesisFilter*>(&e);
    REQUIRE(t != nullptr);
    h.after_update = [t, &failures, &checked](const estimation::UpdateReport&) {
      const Mat6& P = t->covariance();
      if (!P.allFinite() || !spd(P) || (P - P.transpose()).norm() > 1e-12 * P.norm()) ++failures;
      ++checked;
    };
  });
  REQUIRE(checked > 2000);
  REQUIRE(failures == 0);
}

TEST_CASE("mekf estimates the gyro and accelerometer biases", "[estimation][filters][mekf]") {
  auto sc = test::quiet(test::pads_scenario("pads_drift.yaml"));
  sc.spheres[0].hardware.gyro_bias = 0.004;    // 1σ turn-on biases, everything else noise-free
  sc.spheres[0].hardware.accel_bias = 0.001;
  plant::Plant p(sc);
  auto est = estimation::make_estimator(test::pads_config(FilterKind::Mekf), sc.spheres[0].vehicle, sc.testbed, 1);
  est->initialize(test::rough_start(sc.testbed), 0);
  {
    test::PadsHarness h(p, *est);
    h.run(30.0, 4.0);
  }
  const auto& m = dynamic_cast<const estimation::Mekf&>(*est);
  const auto& gb = p.imu(1).gyro_bias();
  const auto& ab = p.imu(1).accel_bias();
  const Vec3 gyro_true(gb[0], gb[1], gb[2]), accel_true(ab[0], ab[1], ab[2]);
  INFO("gyro bias error " << (m.gyro_bias() - gyro_true).norm() << " of " << gyro_true.norm());
  INFO("accel bias error " << (m.accel_bias() - accel_true).norm() << " of " << accel_true.norm());
  REQUIRE(gyro_true.norm() > 1e-3);
  REQUIRE((m.gyro_bias() - gyro_true).norm() < 0.05 * gyro_true.norm());
  REQUIRE((m.accel_bias() - accel_true).norm() < 0.3 * accel_true.norm());
  REQUIRE((m.covariance().diagonal().segment<3>(estimation::kGyroBias).array().sqrt() < 1e-3).all());
}

TEST_CASE("mekf range Jacobian matches finite differences of Eq. 3.61", "[estimation][filters][mekf]") {
  const Vec3 r(1.1, 0.8, 1.2), v(0.03, -0.01, 0.02), sigma(0.1, 0.025, -0.025), t(0.0, 0.3, 1.8);
  const Quaternion q = from_axis_angle(Vec3(1, 2, -1), 0.9);
  const double age = 0.04;
  // h(x) with the error state applied: r_m = r + δr − (v + δv)·age, q = δq(δθ) * q, rate unchanged.
  auto h = [&](const Eigen::Matrix<double, 15, 1>& dx) {
    const Vec3 rm = r + dx.segment<3>(0) - (v + dx.segment<3>(3)) * age;
    const Vec3 dth = dx.segment<3>(6) + dx.segment<3>(9) * age;  // δθ at reception (δθ̇ = −δb_g)
    const Quaternion qm = normalized(compose(Quaternion(0.5 * dth.x(), 0.5 * dth.y(), 0.5 * dth.z(), 1.0), q));
    return (t - rm - theta(qm).transpose() * sigma).norm();
  };
  const estimation::RangePrediction pred = estimation::predict_range(r - v * age, q, sigma, t, age);
  REQUIRE(pred.range == Approx(h(Eigen::Matrix<double, 15, 1>::Zero())));
  for (int i = 0; i < 15; ++i) {
    Eigen::Matrix<double, 15, 1> d = Eigen::Matrix<double, 15, 1>::Zero();
    const double e = 1e-6;
    d[i] = e;
    const double numeric = (h(d) - h(-d)) / (2 * e);
    INFO("state " << i);
    REQUIRE(pred.h[i] == Approx(numeric).margin(1e-7));
  }
}

TEST_CASE("mekf χ² gates: a gross range is rejected and leaves the state alone", "[estimation][filters][mekf]") {
  const auto sc = test::quiet(test::pads_scenario("pads_drift.yaml"));
  int seen = 0;
  std::vector<double> rejected_at;
  const Run r = fly(FilterKind::Mekf, sc, 12.0, 2.0, [&](test::PadsHarness& h, estimation::Estimator&) {
    h.tamper = [&](hal::TofFrame& f, double t) {
      if (t < 9.9 || t > 10.1) return;
      for (int k = 0; k < 6; ++k)
        if (f.valid[1][k] & 1U) {
          f.tof[1][k][0] += 0.3 / 344.0;  // 30 cm of extra path on one receiver
          ++seen;
          return;
        }
    };
  });
  REQUIRE(seen == 1);
  const auto& rep = r.reports[20];  // the flash at t = 10 s
  REQUIRE(rep.ranges_rejected >= 1);
  REQUIRE(rep.transmitters_rejected == 0);
  REQUIRE(rep.accepted);
  REQUIRE(test::rms(r.errors, 10.0, 12.0, &ErrorSample::position) < 3e-4);
}

TEST_CASE("mekf uses inter-sphere ranges when a peer shares its state (6.3)", "[estimation][filters][mekf]") {
  const auto sc = test::pads_scenario("pads_two_spheres.yaml");
  // Sphere 1's filter hears beacons 1 and 2 only, and sphere 2's transmitter.
  auto run = [&](bool share, bool enabled) {
    plant::Plant p(sc);
    estimation::PadsConfig cfg = test::pads_config(FilterKind::Mekf);
    cfg.mekf.inter_sphere = enabled;
    auto est = estimation::make_estimator(cfg, sc.spheres[0].vehicle, sc.testbed, 1);
    est->initialize(test::rough_start(sc.testbed), 0);
    test::PadsHarness h(p, *est, 1);
    h.tamper = [](hal::TofFrame& f, double t) {
      if (t < 1.0) return;  // the first updates acquire with every beacon
      for (int b = 2; b < 5; ++b) f.valid[b].fill(0);
    };
    h.before_update = [&] {
      if (!share) return;
      const plant::BodyState& s2 = p.truth(2);
      State peer;
      peer.position = s2.position;
      peer.velocity = s2.velocity;
      peer.attitude = s2.attitude;
      peer.rate = s2.rate;
      est->set_peer_state(2, peer);
    };
    h.run(30.0, 2.0);
    int used = 0;
    for (const auto& rep : h.reports) used += rep.inter_sphere_used;
    return std::make_pair(used, test::rms(h.errors, 10.0, 30.0, &ErrorSample::position));
  };
  const auto with = run(true, true), without = run(false, true), disabled = run(true, false);
  INFO("position RMS with peer ranges " << with.second << ", without " << without.second);
  REQUIRE(with.first > 100);
  REQUIRE(without.first == 0);
  REQUIRE(disabled.first == 0);
  REQUIRE(with.second < without.second);
  REQUIRE(with.second < 5e-3);
}

TEST_CASE("on the 1-g lab table both filters stay planar and track", "[estimation][filters][lab]") {
  const auto sc = test::pads_scenario("pads_lab.yaml");
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    bool planar = true;
    const Run r = fly(kind, sc, 15.0, 2.0, [&planar](test::PadsHarness& h, estimation::Estimator& e) {
      h.after_update = [&planar, &e](const estimation::UpdateReport&) {
        const State& s = e.state();
        planar = planar && s.velocity.z() == 0.0 && s.attitude.q1() == 0.0 && s.attitude.q2() == 0.0;
      };
    });
    INFO(estimation::filter_name(kind) << ": position RMS " << test::rms(r.errors, 5.0, 15.0, &ErrorSample::position)
                                       << ", attitude RMS " << test::rms(r.errors, 5.0, 15.0, &ErrorSample::attitude) / kDeg);
    REQUIRE(planar);
    REQUIRE(r.reports.front().status == estimation::UpdateStatus::Acquired);
    REQUIRE(test::rms(r.errors, 5.0, 15.0, &ErrorSample::position) < 6e-3);
    REQUIRE(test::rms(r.errors, 5.0, 15.0, &ErrorSample::attitude) < 3.0 * kDeg);
  }
}

TEST_CASE("acquire: false trusts the initial state", "[estimation][filters]") {
  const auto sc = test::quiet(test::pads_scenario("pads_drift.yaml"));
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    plant::Plant p(sc);
    estimation::PadsConfig cfg = test::pads_config(kind);
    cfg.acquire = false;
    auto est = estimation::make_estimator(cfg, sc.spheres[0].vehicle, sc.testbed, 1);
    State s;
    s.position = p.truth(1).position;
    s.velocity = p.truth(1).velocity;
    s.attitude = p.truth(1).attitude;
    s.rate = p.truth(1).rate;
    est->initialize(s, 0);
    REQUIRE(est->acquired());
    test::PadsHarness h(p, *est);
    h.run(3.0, 2.0);
    REQUIRE(h.reports.front().status == estimation::UpdateStatus::Ok);
    REQUIRE(test::rms(h.errors, 0.0, 3.0, &ErrorSample::position) < 1e-3);
  }
}

TEST_CASE("the prototype sphere (three receivers per face, Eqs. 3.18–3.20 throughout) is tracked too",
          "[estimation][filters]") {
  auto sc = test::quiet(test::pads_scenario("pads_drift.yaml"));
  sc.spheres[0].vehicle = load_vehicle(config::resolve("vehicles", "prototype"));  // the hardware model stays quiet
  REQUIRE(sc.spheres[0].vehicle.faces[0].receivers_uv.size() == 3);
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    const Run r = fly(kind, sc, 20.0, 2.0);
    INFO(estimation::filter_name(kind) << ": position RMS " << test::rms(r.errors, 6.0, 20.0, &ErrorSample::position)
                                       << ", attitude RMS " << test::rms(r.errors, 6.0, 20.0, &ErrorSample::attitude) / kDeg);
    REQUIRE(r.reports.front().status == estimation::UpdateStatus::Acquired);
    // Noise-free, but the ultrasound's bias is not common to a face's receivers (their φ differ):
    // that tilts the thesis filter's direction vectors; the mekf corrects each range on its own.
    const bool thesis = kind == FilterKind::Thesis;
    CHECK(test::rms(r.errors, 6.0, 20.0, &ErrorSample::position) < (thesis ? 3e-3 : 3e-4));
    CHECK(test::rms(r.errors, 6.0, 20.0, &ErrorSample::attitude) < (thesis ? 1.0 : 0.15) * kDeg);
  }
}
