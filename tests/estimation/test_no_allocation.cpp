// Real-time rule (docs/DESIGN.md §3): after construction, propagate(), update(),
// set_peer_state(), set_commanded_torque() and initialize() never allocate heap memory — also on
// the gyro-saturation path (Euler's equations, the MEKF's attitude reset) and the re-acquisition
// path. The one allocation probe
// (tests/support/alloc_guard.hpp) counts malloc, calloc, realloc and every operator new — Eigen's
// aligned allocator calls malloc, not new — and is armed only around the estimator calls.
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "pads_harness.hpp"

#include "../support/alloc_guard.hpp"

using namespace spheres;
using estimation::FilterKind;

namespace {

// Arms the probe for a scope and adds what it counted to `total`.
struct Armed {
  explicit Armed(long& total) : total_(total) {}
  ~Armed() { total_ += static_cast<long>(guard_.allocations()); }
  long& total_;
  test::AllocGuard guard_;
};

// Feeds the plant's sensor stream to an estimator, every call counted.
class CountingFeed : public hal::HardwareListener {
 public:
  CountingFeed(plant::Plant& p, estimation::Estimator& e) : p_(p), e_(e) {}
  long allocations = 0;
  int updates = 0, propagations = 0, accepted = 0, acquired = 0, inter = 0, saturated = 0;

  void on_imu(const hal::ImuSample& sample) override {
    hal::ImuSample s = sample;
    const double t = static_cast<double>(s.t_us) * 1e-6;
    if (t > 7.0 && t < 7.5) return;  // an IMU gap: the long-interval path
    // 2 s of a saturated z gyro under a full couple: Euler's equations, covariance growth, and
    // (the modelled attitude drifts from the still truth) the MEKF's attitude reset.
    const bool saturate = t >= 3.0 && t < 5.0;
    if (saturate) {
      s.gyro[2] = 0.872664626;
      s.gyro_saturated = 0b100;
    }
    {
      Armed a(allocations);
      e_.set_commanded_torque(Vec3(0.0, 0.0, saturate ? 0.0188 : 0.0));
      e_.propagate(s);
      saturated += e_.gyro_saturated() ? 1 : 0;
    }
    ++propagations;
  }
  void on_ir(const hal::IrEvent&) override {}
  void on_tof(const hal::TofFrame& f) override {
    hal::TofFrame frame = f;
    const double t = static_cast<double>(f.flash_t_us) * 1e-6;
    if (t > 5.9 && t < 6.1) frame.tof[0][0][0] = std::numeric_limits<double>::quiet_NaN();
    if (t > 8.9 && t < 9.1) frame.valid = {};
    if (t > 3.1 && t < 4.9) frame.valid = {};  // no fix while saturated: the attitude's σ grows past σ0
    // Four frames 0.5 m longer than the truth: the filters lose the estimate and re-acquire.
    if (t > 9.4 && t < 10.4)
      for (auto& tx : frame.tof)
        for (auto& face : tx)
          for (double& tof : face) tof += 0.5 / 344.0;
    State peer;
    const plant::BodyState& s2 = p_.truth(2);
    peer.position = s2.position;
    peer.velocity = s2.velocity;
    peer.attitude = s2.attitude;
    peer.rate = s2.rate;
    estimation::UpdateReport r;
    {
      Armed a(allocations);
      e_.set_peer_state(2, peer);
      r = e_.update(frame);
      if (t > 11.9 && t < 12.1) e_.initialize(e_.state(), e_.time_us());  // re-initialise: acquire again
    }
    ++updates;
    accepted += r.accepted ? 1 : 0;
    acquired += r.status == estimation::UpdateStatus::Acquired ? 1 : 0;
    inter += r.inter_sphere_used;
  }
  void on_radio(const hal::RadioPacket&) override {}

 private:
  plant::Plant& p_;
  estimation::Estimator& e_;
};

}  // namespace

TEST_CASE("the allocation counter sees new, malloc and Eigen's heap", "[estimation][realtime]") {
  long n = 0;
  {
    Armed a(n);
    std::vector<int> v(100);
    v[5] = 1;
  }
  REQUIRE(n > 0);
  n = 0;
  {
    Armed a(n);
    Eigen::MatrixXd m = Eigen::MatrixXd::Identity(20, 20);  // Eigen's aligned_malloc
    REQUIRE(m(3, 3) == 1.0);
  }
  REQUIRE(n > 0);
  n = 0;
  {
    Armed a(n);
    void* volatile p = std::malloc(64);  // volatile: the pair must not be optimised away
    std::free(p);
  }
  REQUIRE(n == 1);
}

TEST_CASE("propagate, update, set_peer_state and initialize never allocate", "[estimation][realtime]") {
  auto sc = test::pads_scenario("pads_two_spheres.yaml");
  sc.ultrasound.echo_rate = 0.05;
  for (FilterKind kind : {FilterKind::Thesis, FilterKind::Mekf}) {
    INFO(estimation::filter_name(kind));
    plant::Plant p(sc);
    auto est = estimation::make_estimator(test::pads_config(kind), sc.spheres[0].vehicle, sc.testbed, 1);
    est->initialize(test::rough_start(sc.testbed), 0);
    CountingFeed feed(p, *est);
    p.hardware(1).set_listener(&feed);
    for (long k = 0; k < 15000; ++k) {
      if (k % 250 == 0) p.hardware(1).request_ir_flash();  // 4 Hz
      p.step();
    }
    p.hardware(1).set_listener(nullptr);
    REQUIRE(feed.propagations > 1400);
    REQUIRE(feed.updates == 60);
    REQUIRE(feed.accepted > 40);
    REQUIRE(feed.acquired >= 3);  // the first update, after the re-initialisation, after the loss
    REQUIRE(feed.saturated >= 190);  // 2 s at 100 Hz
    REQUIRE(est->reacquisitions() >= 1);
    if (kind == FilterKind::Mekf) REQUIRE(feed.inter > 0);  // the inter-sphere path ran too
    REQUIRE(feed.allocations == 0);
  }
}
