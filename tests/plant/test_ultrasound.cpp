// Beacons and IR (Section 3.2.2, Fig. 3-2; 3.3.2): times of flight against geometry for known
// poses, visibility (at most three faces per beacon), blocking, the bias law, echoes, the
// inter-sphere transmitters and the timing of a flash.
#include <cmath>
#include <vector>

#include <catch2/catch.hpp>

#include "../support/random.hpp"
#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

struct Recorder : hal::HardwareListener {
  std::vector<hal::IrEvent> ir;
  std::vector<hal::TofFrame> tof;
  std::vector<hal::Micros> tof_at;
  const hal::Hardware* hw = nullptr;
  void on_imu(const hal::ImuSample&) override {}
  void on_ir(const hal::IrEvent& e) override { ir.push_back(e); }
  void on_tof(const hal::TofFrame& f) override {
    tof.push_back(f);
    tof_at.push_back(hw ? hw->now_us() : 0);
  }
  void on_radio(const hal::RadioPacket&) override {}
};

// One flash at t = 0 from sphere 1 and the frames it produces.
std::vector<hal::TofFrame> flash_once(plant::Plant& p, std::vector<Recorder>& recs) {
  recs.resize(static_cast<std::size_t>(p.sphere_count()));
  for (int i = 0; i < p.sphere_count(); ++i) {
    recs[static_cast<std::size_t>(i)].hw = &p.hardware(p.scenario().spheres[static_cast<std::size_t>(i)].id);
    p.hardware(p.scenario().spheres[static_cast<std::size_t>(i)].id).set_listener(&recs[static_cast<std::size_t>(i)]);
  }
  p.hardware(p.scenario().spheres[0].id).request_ir_flash();
  p.run_until(0.2);
  std::vector<hal::TofFrame> frames;
  for (auto& r : recs) {
    REQUIRE(r.tof.size() == 1);
    frames.push_back(r.tof[0]);
  }
  return frames;
}

}  // namespace

TEST_CASE("times of flight equal path length / speed of sound for known poses", "[plant][ultrasound]") {
  test::Random rnd(21);
  for (int trial = 0; trial < 5; ++trial) {
    auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
    sc.spheres[0].initial.position = Vec3(rnd.uniform(0.6, 1.4), rnd.uniform(0.6, 1.4), rnd.uniform(0.6, 1.4));
    sc.spheres[0].initial.attitude = rnd.unit_quaternion();
    plant::Plant p(sc);
    std::vector<Recorder> recs;
    const hal::TofFrame f = flash_once(p, recs)[0];
    const auto& v = sc.spheres[0].vehicle;
    const double c = 331.3 * std::sqrt(1.0 + sc.testbed.temperature / 273.15);
    const Mat3 b2g = theta(sc.spheres[0].initial.attitude).transpose();
    int heard = 0;
    for (int b = 0; b < 5; ++b) {
      const Beacon& beacon = sc.testbed.beacons[static_cast<std::size_t>(b)];
      int faces_heard = 0;
      for (int fi = 0; fi < 6; ++fi) {
        const ReceiverFace& face = v.faces[static_cast<std::size_t>(fi)];
        bool any = false;
        for (int ri = 0; ri < 4; ++ri) {
          const Vec3 rx = sc.spheres[0].initial.position + b2g * face.receivers_body[static_cast<std::size_t>(ri)];
          const Vec3 to_beacon = beacon.position - rx;
          const double cos_phi = (b2g * face.normal()).dot(to_beacon.normalized());
          const double cos_psi = -to_beacon.normalized().dot(beacon.pointing);
          const bool expect = cos_phi >= std::cos(sc.ultrasound.receiver_cone) &&
                              cos_psi >= std::cos(sc.ultrasound.transmitter_cone);
          // Right at the cone edge the receiver's motion could flip it; the sphere is at rest here.
          REQUIRE(f.is_valid(b, fi, ri) == expect);
          if (expect) {
            REQUIRE(f.tof[static_cast<std::size_t>(b)][static_cast<std::size_t>(fi)][static_cast<std::size_t>(ri)] ==
                    Approx(to_beacon.norm() / c).epsilon(1e-12));
            ++heard;
            any = true;
          }
        }
        faces_heard += any;
      }
      REQUIRE(faces_heard <= 3);  // Section 3.2.2: "a maximum of three of the six faces"
    }
    REQUIRE(heard > 0);
  }
}

TEST_CASE("a beacon is seen by at most three faces, over many random poses", "[plant][ultrasound]") {
  test::Random rnd(22);
  int max_faces = 0;
  for (int trial = 0; trial < 40; ++trial) {
    auto sc = test::scenario("plant_one_sphere.yaml");  // with noise and echoes
    sc.spheres[0].initial.position = Vec3(rnd.uniform(0.3, 1.7), rnd.uniform(0.3, 1.7), rnd.uniform(0.3, 1.7));
    sc.spheres[0].initial.attitude = rnd.unit_quaternion();
    plant::Plant p(sc);
    std::vector<Recorder> recs;
    const hal::TofFrame f = flash_once(p, recs)[0];
    for (int b = 0; b < hal::kTransmitters; ++b) {
      int faces = 0;
      for (int fi = 0; fi < 6; ++fi) faces += f.valid[static_cast<std::size_t>(b)][static_cast<std::size_t>(fi)] != 0;
      max_faces = std::max(max_faces, faces);
      REQUIRE(faces <= 3);
    }
  }
  REQUIRE(max_faces >= 2);
}

TEST_CASE("the range bias follows the (φ, ψ, range) law of the testbed", "[plant][ultrasound]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  auto& u = sc.ultrasound;
  u.bias_receiver_60deg = 0.010;
  u.bias_transmitter_45deg = 0.003;
  u.bias_per_meter = 0.001;
  plant::Plant p(sc);
  plant::PathGeometry g;
  g.cos_phi = std::cos(60.0 * 3.14159265358979 / 180.0);
  g.cos_psi = 1.0;
  g.range = 0.0;
  REQUIRE(p.ultrasound().bias(g) == Approx(0.010));  // "up to 10 mm at φ = 60°"
  REQUIRE(g.phi() == Approx(3.14159265358979 / 3));
  g.cos_phi = 1.0;
  g.cos_psi = std::cos(45.0 * 3.14159265358979 / 180.0);
  REQUIRE(p.ultrasound().bias(g) == Approx(0.003));
  g.cos_psi = 1.0;
  g.range = 2.0;
  REQUIRE(p.ultrasound().bias(g) == Approx(0.002));
  g.range = 0.0;
  REQUIRE(p.ultrasound().bias(g) == 0.0);  // head-on, no bias

  // In a frame: each heard time of flight is (range + bias)/c for its own φ, ψ and range.
  std::vector<Recorder> recs;
  const hal::TofFrame f = flash_once(p, recs)[0];
  const auto& v = sc.spheres[0].vehicle;
  const double c = sc.testbed.speed_of_sound();
  int checked = 0;
  for (int b = 0; b < 5; ++b)
    for (int fi = 0; fi < 6; ++fi)
      for (int ri = 0; ri < 4; ++ri) {
        if (!f.is_valid(b, fi, ri)) continue;
        const Beacon& beacon = sc.testbed.beacons[static_cast<std::size_t>(b)];
        const Vec3 rx = sc.spheres[0].initial.position + v.faces[static_cast<std::size_t>(fi)].receivers_body[static_cast<std::size_t>(ri)];
        const Vec3 d = (beacon.position - rx).normalized();
        const double cos_phi = v.faces[static_cast<std::size_t>(fi)].normal().dot(d);
        const double cos_psi = -d.dot(beacon.pointing);
        const double range = (beacon.position - rx).norm();
        const double bias = 0.010 * (1 - cos_phi) / 0.5 + 0.003 * (1 - cos_psi) / (1 - std::sqrt(0.5)) + 0.001 * range;
        REQUIRE(f.tof[static_cast<std::size_t>(b)][static_cast<std::size_t>(fi)][static_cast<std::size_t>(ri)] * c ==
                Approx(range + bias).epsilon(1e-12));
        ++checked;
      }
  REQUIRE(checked > 10);
}

TEST_CASE("another sphere in the way blocks the path", "[plant][ultrasound]") {
  // Beacon 4 at (0.2, 1.8, 0.0); sphere 1 far along the line from it, sphere 2 halfway between.
  auto sc = test::noise_free(test::scenario("plant_three_spheres.yaml"));
  sc.spheres.resize(2);
  const Vec3 b4 = sc.testbed.beacons[3].position;
  const Vec3 dir = (Vec3(1.0, 1.0, 1.0) - b4).normalized();
  sc.spheres[0].initial.position = b4 + 1.6 * dir;
  sc.spheres[1].initial.position = b4 + 0.8 * dir;
  plant::Plant p(sc);
  std::vector<Recorder> recs;
  const auto frames = flash_once(p, recs);
  int heard_1 = 0, heard_2 = 0;
  for (int fi = 0; fi < 6; ++fi) {
    heard_1 += frames[0].valid[3][static_cast<std::size_t>(fi)] != 0;
    heard_2 += frames[1].valid[3][static_cast<std::size_t>(fi)] != 0;
  }
  REQUIRE(heard_2 > 0);   // the near sphere hears beacon 4
  REQUIRE(heard_1 == 0);  // the far one is in its shadow
  REQUIRE(plant::segment_hits(Vec3(0, 0, 0), Vec3(2, 0, 0), {Vec3(1, 0.05, 0), 0.1}));
  REQUIRE_FALSE(plant::segment_hits(Vec3(0, 0, 0), Vec3(2, 0, 0), {Vec3(1, 0.15, 0), 0.1}));
}

TEST_CASE("a sphere grazing the paths shadows exactly the receivers whose own path crosses it", "[plant][ultrasound]") {
  // Sphere 2 is put near the line from beacon 4 to sphere 1, up to a shell and a half off it, so
  // that it blocks some of sphere 1's receivers and not others. The expected receptions are the
  // cones and the two bodies (sphere 2's shell, sphere 1's own inner sphere at 0.95 of its nearest
  // face) tested for every receiver's own path, with no shortcut; the plant leaves out bodies far
  // from the centre's path and the own body for outward paths, which must change nothing.
  test::Random rnd(23);
  int partial = 0, fully_heard = 0;
  for (int trial = 0; trial < 60; ++trial) {
    auto sc = test::noise_free(test::scenario("plant_three_spheres.yaml"));
    sc.spheres.resize(2);
    const Vec3 b4 = sc.testbed.beacons[3].position;
    const Vec3 target(rnd.uniform(0.9, 1.3), rnd.uniform(0.8, 1.2), rnd.uniform(0.9, 1.3));
    const Vec3 dir = (target - b4).normalized();
    const Vec3 side = dir.cross(Vec3(0.3, 0.5, 0.8).normalized()).normalized();
    const double r2 = 0.5 * sc.spheres[1].vehicle.shell_diameter;
    sc.spheres[0].initial.position = target;
    sc.spheres[0].initial.attitude = rnd.unit_quaternion();
    sc.spheres[1].initial.position = b4 + rnd.uniform(0.5, 0.8) * (target - b4).norm() * dir + rnd.uniform(0.0, 3.0 * r2) * side;
    plant::Plant p(sc);
    std::vector<Recorder> recs;
    const hal::TofFrame f = flash_once(p, recs)[0];
    const auto& v = sc.spheres[0].vehicle;
    const Mat3 b2g = theta(sc.spheres[0].initial.attitude).transpose();
    double nearest_face = 1e9;
    for (const ReceiverFace& face : v.faces) nearest_face = std::min(nearest_face, face.center.norm());
    const plant::Occluder other{sc.spheres[1].initial.position, r2};
    const plant::Occluder own{target, 0.95 * nearest_face};
    const Beacon& beacon = sc.testbed.beacons[3];
    int in_cones = 0, shadowed = 0;
    for (int fi = 0; fi < 6; ++fi) {
      const ReceiverFace& face = v.faces[static_cast<std::size_t>(fi)];
      for (int ri = 0; ri < 4; ++ri) {
        const Vec3 rx = target + b2g * face.receivers_body[static_cast<std::size_t>(ri)];
        const Vec3 to_beacon = (beacon.position - rx).normalized();
        const bool cones = (b2g * face.normal()).dot(to_beacon) >= std::cos(sc.ultrasound.receiver_cone) &&
                           -to_beacon.dot(beacon.pointing) >= std::cos(sc.ultrasound.transmitter_cone);
        const bool blocked = plant::segment_hits(rx, beacon.position, other) || plant::segment_hits(rx, beacon.position, own);
        REQUIRE(f.is_valid(3, fi, ri) == (cones && !blocked));
        in_cones += cones;
        shadowed += cones && blocked;
      }
    }
    if (shadowed > 0 && shadowed < in_cones) ++partial;
    if (in_cones > 0 && shadowed == 0) ++fully_heard;
  }
  REQUIRE(partial >= 5);      // the grazing cases are there
  REQUIRE(fully_heard >= 5);  // and the clear ones
}

TEST_CASE("echoes arrive late at the configured rate, noise has the configured σ", "[plant][ultrasound]") {
  auto sc = test::scenario("plant_one_sphere.yaml");
  sc.ultrasound.bias_receiver_60deg = sc.ultrasound.bias_transmitter_45deg = 0.0;
  sc.ultrasound.bias_per_meter = 0.0;
  const double rate = sc.ultrasound.echo_rate;
  REQUIRE(rate == 0.02);  // the documented default
  plant::Plant p(sc);
  auto clean = test::noise_free(sc);
  plant::Plant truth(clean);
  std::vector<Recorder> recs(1), recs_truth(1);
  p.hardware(1).set_listener(&recs[0]);
  truth.hardware(1).set_listener(&recs_truth[0]);
  for (int k = 0; k < 300; ++k) {  // 300 flashes at ~6.7 Hz
    p.hardware(1).request_ir_flash();
    truth.hardware(1).request_ir_flash();
    p.run_until(0.15 * (k + 1));
    truth.run_until(0.15 * (k + 1));
  }
  REQUIRE(recs[0].tof.size() == 300);
  const double c = sc.testbed.speed_of_sound();
  int n = 0, late = 0;
  double s2 = 0.0;
  for (std::size_t k = 0; k < recs[0].tof.size(); ++k)
    for (int b = 0; b < 5; ++b)
      for (int fi = 0; fi < 6; ++fi)
        for (int ri = 0; ri < 4; ++ri) {
          const auto& f = recs[0].tof[k];
          if (!f.is_valid(b, fi, ri)) continue;
          const double err = (f.tof[static_cast<std::size_t>(b)][static_cast<std::size_t>(fi)][static_cast<std::size_t>(ri)] -
                              recs_truth[0].tof[k].tof[static_cast<std::size_t>(b)][static_cast<std::size_t>(fi)][static_cast<std::size_t>(ri)]) * c;
          ++n;
          if (err > 0.1) ++late;  // an echo adds at least 0.2 m; noise never reaches 0.1 m (50 σ)
          else s2 += err * err;
        }
  const double frac = static_cast<double>(late) / n;
  const double sigma = std::sqrt(rate * (1 - rate) / n);
  INFO(n << " receptions, " << late << " echoes");
  REQUIRE(std::fabs(frac - rate) < 4 * sigma);
  REQUIRE(std::sqrt(s2 / (n - late)) == Approx(sc.ultrasound.range_noise).epsilon(0.05));
}

TEST_CASE("flash timing: IR to all spheres at once, inter-sphere transmitters, frame after the last slot", "[plant][ultrasound]") {
  auto sc = test::noise_free(test::scenario("plant_three_spheres.yaml"));
  sc.spheres[1].initial.attitude = from_axis_angle(Vec3::UnitZ(), 2.0 * 3.14159265358979 / 3.0);  // +x face towards sphere 3
  plant::Plant p(sc);
  std::vector<Recorder> recs;
  const auto frames = flash_once(p, recs);
  for (const auto& r : recs) {
    REQUIRE(r.ir.size() == 1);
    REQUIRE(r.ir[0].t_us == 0);
    REQUIRE(r.ir[0].source == 1);
    // Delivered once the last slot (sphere 3's transmitter, 94 ms) plus the longest flight is over.
    REQUIRE(r.tof_at[0] == 94000 + 15000);
  }
  // Sphere 2's transmitter (+x face) points at body x rotated 120° about z, towards sphere 3,
  // which hears it at the geometric range; nobody hears himself.
  const double c = sc.testbed.speed_of_sound();
  int from2_to3 = 0;
  for (int fi = 0; fi < 6; ++fi) {
    REQUIRE(frames[1].valid[6][static_cast<std::size_t>(fi)] == 0);  // transmitter 6 = sphere 2
    for (int ri = 0; ri < 4; ++ri)
      if (frames[2].is_valid(6, fi, ri)) {
        const auto& v = sc.spheres[2].vehicle;
        const Mat3 b2g2 = theta(sc.spheres[1].initial.attitude).transpose();
        const Vec3 tx = sc.spheres[1].initial.position + b2g2 * v.faces[0].center;
        const Vec3 rx = sc.spheres[2].initial.position + v.faces[static_cast<std::size_t>(fi)].receivers_body[static_cast<std::size_t>(ri)];
        REQUIRE(frames[2].tof[6][static_cast<std::size_t>(fi)][static_cast<std::size_t>(ri)] == Approx((tx - rx).norm() / c).epsilon(1e-12));
        ++from2_to3;
      }
  }
  REQUIRE(from2_to3 > 0);
  // A flash requested while pings are still out is refused and counted.
  p.hardware(1).request_ir_flash();
  p.step();
  p.hardware(2).request_ir_flash();
  p.step();
  REQUIRE(p.counters().flashes == 2);
  REQUIRE(p.counters().flashes_ignored == 1);
}
