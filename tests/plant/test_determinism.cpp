// Determinism (docs/DESIGN.md §6): one seed fixes every random draw — the same seed gives bit-identical
// sensor streams, another seed different ones.
#include <cstring>
#include <type_traits>
#include <vector>

#include <catch2/catch.hpp>

#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

struct Bytes : hal::HardwareListener {
  std::vector<unsigned char> data;
  // Field by field: struct padding is not part of the data.
  template <typename T>
  void add(const T& x) {
    static_assert(std::is_arithmetic_v<T>);
    const auto* p = reinterpret_cast<const unsigned char*>(&x);
    data.insert(data.end(), p, p + sizeof(T));
  }
  void on_imu(const hal::ImuSample& s) override {
    add(s.t_us);
    for (double a : s.accel) add(a);
    for (double g : s.gyro) add(g);
    add(s.gyro_saturated);
  }
  void on_ir(const hal::IrEvent& e) override {
    add(e.t_us);
    add(e.source);
  }
  void on_tof(const hal::TofFrame& f) override {
    add(f.flash_t_us);
    for (int t = 0; t < hal::kTransmitters; ++t)
      for (int fi = 0; fi < hal::kFaces; ++fi) {
        add(f.valid[static_cast<std::size_t>(t)][static_cast<std::size_t>(fi)]);
        for (int r = 0; r < hal::kReceiversPerFace; ++r)
          if (f.is_valid(t, fi, r)) add(f.tof[static_cast<std::size_t>(t)][static_cast<std::size_t>(fi)][static_cast<std::size_t>(r)]);
      }
  }
  void on_radio(const hal::RadioPacket& p) override {
    add(p.from);
    add(p.to_mask);
    add(p.sent_us);
    add(p.length);
  }
};

// Three spheres for 3 s: IMU at 100 Hz, flashes at 8 Hz, a few pulses and radio messages.
std::vector<unsigned char> record(std::uint64_t seed) {
  auto sc = test::scenario("plant_three_spheres.yaml");
  sc.seed = seed;
  sc.sts.loss = 0.3;
  plant::Plant p(sc);
  std::vector<Bytes> rec(3);
  for (int id = 1; id <= 3; ++id) p.hardware(id).set_listener(&rec[static_cast<std::size_t>(id - 1)]);
  for (int k = 0; k < 3000; ++k) {
    if (k % 125 == 0) p.hardware(1).request_ir_flash();
    if (k % 100 == 0) {
      p.hardware(2).set_valves({p.tick(), 0b1});
      p.hardware(2).set_valves({p.tick() + 30, 0});
      hal::RadioPacket m;
      m.channel = hal::Channel::STS;
      m.to_mask = hal::sphere_mask(1) | hal::sphere_mask(3);
      m.length = 8;
      p.hardware(2).radio_send(m);
    }
    p.step();
  }
  std::vector<unsigned char> all;
  for (auto& r : rec) all.insert(all.end(), r.data.begin(), r.data.end());
  Bytes truth;
  const auto& s = p.truth(2);
  for (int i = 0; i < 3; ++i) truth.add(s.position[i]);
  for (int i = 0; i < 4; ++i) truth.add(s.attitude.v[i]);
  all.insert(all.end(), truth.data.begin(), truth.data.end());
  return all;
}

}  // namespace

TEST_CASE("the same seed gives bit-identical sensor streams, another seed differs", "[plant][determinism]") {
  const auto a = record(42), b = record(42), c = record(43);
  REQUIRE(a.size() > 50000);  // 900 IMU samples, 24 frames, radio packets
  REQUIRE(a.size() == b.size());
  REQUIRE(std::memcmp(a.data(), b.data(), a.size()) == 0);
  REQUIRE((a.size() != c.size() || std::memcmp(a.data(), c.data(), a.size()) != 0));
}
