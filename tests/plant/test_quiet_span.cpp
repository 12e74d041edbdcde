// The plant's quiet spans (plant.hpp: quiet_ms, step_quiet; world.hpp: coast): milliseconds with
// nothing to do but the world's step and the IMU's integrals. Checked for what bounds a span (an
// IMU sample, a valve, a thrust tail, a radio packet, a fault's time) and against step(): the same
// inputs flown with spans wherever they are allowed give the same events, truth and counters.
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "plant_fixtures.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

// Every event's fields, as bytes (padding left out).
struct Events : hal::HardwareListener {
  std::vector<double> data;
  void on_imu(const hal::ImuSample& s) override {
    data.push_back(static_cast<double>(s.t_us));
    data.insert(data.end(), s.accel.begin(), s.accel.end());
    data.insert(data.end(), s.gyro.begin(), s.gyro.end());
  }
  void on_ir(const hal::IrEvent& e) override { data.push_back(static_cast<double>(e.t_us)); }
  void on_tof(const hal::TofFrame& f) override {
    data.push_back(static_cast<double>(f.flash_t_us));
    for (int t = 0; t < hal::kTransmitters; ++t)
      for (int fi = 0; fi < hal::kFaces; ++fi)
        for (int r = 0; r < hal::kReceiversPerFace; ++r)
          if (f.is_valid(t, fi, r)) data.push_back(f.tof[static_cast<std::size_t>(t)][static_cast<std::size_t>(fi)][static_cast<std::size_t>(r)]);
  }
  void on_radio(const hal::RadioPacket& p) override { data.push_back(static_cast<double>(p.sent_us)); }
};

// Inputs at fixed ticks: flashes, pulses on two spheres, a radio message.
bool input_at(std::int64_t k) { return k % 125 == 0 || k % 100 == 0 || k % 100 == 23 || k % 300 == 7; }
void give_inputs(plant::Plant& p, std::int64_t k) {
  if (k % 125 == 0) p.hardware(1).request_ir_flash();
  if (k % 100 == 0) p.hardware(2).set_valves({p.tick(), 0b1});
  if (k % 100 == 23) p.hardware(2).set_valves({p.tick(), 0});
  if (k % 300 == 7) {
    p.hardware(3).set_valves({p.tick(), 0b100000});
    p.hardware(3).set_valves({p.tick() + 4, 0});
    hal::RadioPacket m;
    m.channel = hal::Channel::STS;
    m.to_mask = hal::sphere_mask(1) | hal::sphere_mask(2);
    m.length = 8;
    p.hardware(3).radio_send(m);
  }
}

struct Flight {
  std::vector<std::vector<double>> events;
  std::vector<double> truth;
  std::uint64_t steps = 0, imu = 0, frames = 0;
  std::int64_t quiet_ms = 0, busy_ms = 0;
  std::int64_t coasted_ms = 0;  // of busy_ms, in runs the plant coasted (after_step once per run)
};

// spans: quiet spans (step_quiet); busy: also busy spans (step_busy) where no quiet one is open;
// tank > 0: sphere 1's propellant [kg].
Flight fly(bool spans, std::int64_t ticks, bool busy = false, double tank = 0.0) {
  auto sc = test::scenario("plant_three_spheres.yaml");
  sc.spheres[0].faults.push_back({4, plant::FaultType::StuckOpen, 1.0, 2.5345});  // a fault inside a span
  if (tank > 0.0) sc.spheres[0].vehicle.propellant.initial_mass = tank;
  plant::Plant p(sc);
  std::vector<Events> ev(3);
  for (int id = 1; id <= 3; ++id) p.hardware(id).set_listener(&ev[static_cast<std::size_t>(id - 1)]);
  Flight f;
  for (std::int64_t k = 0; k < ticks;) {
    if (input_at(k)) give_inputs(p, k);
    hal::Millis n = spans ? p.quiet_ms() : 0;
    const bool busy_span = busy && n == 0;
    if (busy_span) n = p.busy_ms();
    for (hal::Millis j = 1; j <= n; ++j)  // a span stops short of the next input
      if (input_at(k + j) || k + j >= ticks) n = j - 1;
    if (n > 0 && busy_span) {
      // after_step runs after each step, at its tick, or once after a coasted run of them, after
      // each of which every sphere was clear of the walls (so a harness watching them missed
      // nothing).
      std::int64_t last = k;
      p.step_busy(n, [&] {
        REQUIRE(p.tick() > last);
        if (p.tick() > last + 1) {
          f.coasted_ms += p.tick() - last;
          for (int id = 1; id <= 3; ++id) REQUIRE(p.truth_clear_of_walls(id));
        }
        last = p.tick();
      });
      CHECK(last == k + n);
      f.busy_ms += n;
      k += n;
    } else if (n > 0) {
      p.step_quiet(n);
      f.quiet_ms += n;
      k += n;
    } else {
      p.step();
      ++k;
    }
    REQUIRE(p.tick() == k);
  }
  for (auto& e : ev) f.events.push_back(e.data);
  for (int id = 1; id <= 3; ++id) {
    const plant::BodyState& s = p.truth(id);
    for (int i = 0; i < 3; ++i) f.truth.push_back(s.position[i]);
    for (int i = 0; i < 3; ++i) f.truth.push_back(s.rate[i]);
    for (int i = 0; i < 4; ++i) f.truth.push_back(s.attitude.v[i]);
    f.truth.push_back(p.thrusters(id).propellant_used());
    f.truth.push_back(p.thrusters(id).empty_at());
  }
  f.steps = p.counters().steps;
  f.imu = p.counters().imu_samples;
  f.frames = p.counters().tof_frames;
  return f;
}

// b flew what a flew: the same counters, every event and the final truth, bit for bit.
void check_same_flight(const Flight& a, const Flight& b) {
  CHECK(b.steps == a.steps);
  CHECK(b.imu == a.imu);
  CHECK(b.frames == a.frames);
  REQUIRE(b.events.size() == a.events.size());
  for (std::size_t i = 0; i < a.events.size(); ++i) {
    REQUIRE(b.events[i].size() == a.events[i].size());
    CHECK(std::memcmp(b.events[i].data(), a.events[i].data(), a.events[i].size() * sizeof(double)) == 0);
  }
  REQUIRE(b.truth.size() == a.truth.size());
  CHECK(std::memcmp(b.truth.data(), a.truth.data(), a.truth.size() * sizeof(double)) == 0);
}

}  // namespace

TEST_CASE("quiet spans fly to the same events, truth and counters as step()", "[plant][quiet_span]") {
  const Flight a = fly(false, 3000), b = fly(true, 3000);
  INFO("milliseconds in spans: " << b.quiet_ms);
  CHECK(b.quiet_ms > 1000);  // most of the flight
  CHECK(a.quiet_ms == 0);
  CHECK(a.imu == 3 * 300);
  check_same_flight(a, b);
}

TEST_CASE("busy spans (valves open) fly to the same events, truth and counters as step()", "[plant][quiet_span][busy_span]") {
  const Flight a = fly(false, 3000), b = fly(true, 3000, true);
  INFO("milliseconds in quiet spans: " << b.quiet_ms << ", in busy spans: " << b.busy_ms);
  CHECK(b.busy_ms > 100);  // the pulses' milliseconds (sphere 2: 23 ms of every 100, sphere 3: 4 of 300)
  CHECK(b.quiet_ms > 1000);
  // Many of them in the pulses' steady parts, coasted (sphere 1's stuck-open valve from 2.53 s,
  // through a mass update every 0.1 g, included).
  INFO("coasted: " << b.coasted_ms << " ms");
  CHECK(b.coasted_ms > b.busy_ms / 4);
  check_same_flight(a, b);
}

TEST_CASE("busy spans: a tank that runs dry in a pulse's steady part, and the mass updates before it", "[plant][busy_span]") {
  // Sphere 1's stuck-open valve (from 2.5345 s) uses 2.1e-4 kg/s: over the 1.47 s to 4 s, three
  // mass updates (every 0.1 g), in the steady part, where busy spans coast (Plant::step_busy). A
  // tank 0.05 g short of what that flight uses runs dry there, 0.24 s before the end. The
  // coasting must stop at each update and at the dry step.
  const Flight nominal = fly(false, 4000);
  const double used = nominal.truth[10];  // sphere 1's propellant_used (truth: 12 values a sphere)
  INFO("sphere 1 used " << used << " kg");
  REQUIRE(nominal.truth[11] < 0.0);  // not empty
  REQUIRE(used > 3e-4);              // three updates at least
  const Flight a = fly(false, 4000, false, used - 5e-5), b = fly(true, 4000, true, used - 5e-5);
  INFO("busy: " << b.busy_ms << " ms, coasted " << b.coasted_ms << " ms");
  CHECK(a.truth[11] > 3.5);  // ran dry while the stuck valve was open
  CHECK(a.truth[11] < 4.0);
  CHECK(b.coasted_ms > 500);
  check_same_flight(a, b);
}

TEST_CASE("a busy span ends before an IMU sample, a radio packet to send and a flash", "[plant][busy_span]") {
  auto sc = test::scenario("plant_three_spheres.yaml");
  plant::Plant p(sc);
  p.hardware(2).set_valves({p.tick(), 0b1});  // a valve open: no quiet span, a busy one
  p.step();
  CHECK(p.quiet_ms() == 0);
  const hal::Millis b = p.busy_ms();
  CHECK(b > 0);
  // The IMU samples at 100 Hz: the busy span stops before the step that delivers the next one.
  CHECK(b <= 9);
  CHECK_THROWS_AS(p.step_busy(b + 1), std::logic_error);
  p.step_busy(b);
  CHECK(p.busy_ms() == 0);  // the sample's step
  p.step();
  CHECK(p.busy_ms() > 0);
  hal::RadioPacket m;
  m.channel = hal::Channel::STS;
  m.to_mask = hal::sphere_mask(1);
  m.length = 8;
  p.hardware(3).radio_send(m);
  CHECK(p.busy_ms() == 0);  // a packet to send: step() sends it
  p.step();
  p.hardware(1).request_ir_flash();
  CHECK(p.busy_ms() == 0);  // a flash to start
}

TEST_CASE("a quiet span ends before an IMU sample, a valve, a thrust tail, a radio arrival and a fault", "[plant][quiet_span]") {
  auto sc = test::noise_free(test::scenario("plant_one_sphere.yaml"));
  sc.spheres[0].faults.push_back({5, plant::FaultType::StuckOpen, 1.0, 0.0555});
  const double fall = sc.spheres[0].hardware.valve_fall_time;
  REQUIRE(fall > 0.0);
  REQUIRE(sc.spheres[0].hardware.imu_sample_rate == 100.0);
  plant::Plant p(sc);

  p.step();  // tick 1, with the IMU's first sample; its next is at tick 10
  CHECK(p.quiet_ms() == 8);  // ticks 2..9 quiet; the step to tick 10 delivers a sample
  CHECK_THROWS_AS(p.step_quiet(9), std::logic_error);
  p.step_quiet(8);
  CHECK(p.tick() == 9);
  CHECK(p.quiet_ms() == 0);
  p.step();  // tick 10: the sample
  CHECK(p.quiet_ms() == 9);

  // A valve command waiting, then the valve open: no span.
  p.hardware(1).set_valves({p.tick(), 0b1});
  CHECK(p.quiet_ms() == 0);
  p.step();
  CHECK(p.thrusters(1).valve_mask() == 0b1);
  CHECK(p.quiet_ms() == 0);
  p.hardware(1).set_valves({p.tick(), 0});
  p.step();  // tick 12: closed at 11 ms; its thrust decays for `fall`
  CHECK(p.thrusters(1).valve_mask() == 0);
  const auto tail_ticks = static_cast<std::int64_t>(std::ceil(fall / 0.001 - 1e-9));
  std::int64_t waited = 0;
  while (p.quiet_ms() == 0 && p.tick() < 19) {
    p.step();
    ++waited;
  }
  CHECK(waited + 1 >= tail_ticks);  // no span while the tail is still pushing
  REQUIRE(p.tick() < 19);

  // A radio packet handed over (sent at the next step), then in flight: the span ends before
  // the step that delivers it.
  while (p.tick() < 20) p.step();
  CHECK(p.quiet_ms() == 9);
  p.radio(hal::Channel::STS).set_participants(0b0011);  // the ground and sphere 1
  hal::RadioPacket m;
  m.channel = hal::Channel::STS;
  m.to_mask = hal::kGroundMask;
  m.length = 4;
  REQUIRE(p.hardware(1).radio_send(m));
  CHECK(p.quiet_ms() == 0);
  p.step();
  const double arrival = p.radio(hal::Channel::STS).next_arrival();
  REQUIRE(arrival > p.time());
  REQUIRE(arrival < 0.029);  // before the next IMU sample, so it is what bounds the span
  std::int64_t due = p.tick() + 1;
  while (static_cast<double>(due) * 0.001 < arrival) ++due;
  CHECK(p.quiet_ms() == due - p.tick() - 1);
  p.step_quiet(p.quiet_ms());
  CHECK(p.quiet_ms() == 0);
  p.step();  // delivers it
  CHECK(p.radio(hal::Channel::STS).next_arrival() == std::numeric_limits<double>::infinity());

  // The stuck-open fault at 55.5 ms: steps starting at 50..55 ms are quiet, the one at 56 ms
  // applies it.
  while (p.tick() < 50) p.step();
  CHECK(p.quiet_ms() == 6);
  p.step_quiet(6);
  CHECK(p.thrusters(1).valve_mask() == 0);
  CHECK(p.quiet_ms() == 0);
  p.step();
  CHECK(p.thrusters(1).valve_mask() == 0b10000);
  CHECK(p.quiet_ms() == 0);  // a valve open: never quiet
}
