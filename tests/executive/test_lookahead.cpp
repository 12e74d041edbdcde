// The look-ahead the HIL lockstep stands on (Vehicle::next_unforeseen_ms, Vehicle::preview_valves;
// apps/sphere_exec/exec_link.hpp), checked in process against what the tasks then really do:
// examples 2 and 3 fly in lockstep with every vehicle's hardware wrapped in a recorder; after each
// millisecond R the test asks every vehicle what it will command before it must run again, and in
// the milliseconds that follow, up to the first one the promise does not cover (next_ms, or one
// after a waking event: a radio delivery, or a sensor event before wake_until), the vehicle must
// issue exactly the foreseen valve commands and no radio packet or IR flash.
#include <catch2/catch.hpp>

#include <map>

#include "scenario_support.hpp"
#include "spheres/executive/flight_software.hpp"
#include "spheres/executive/ground_station.hpp"
#include "spheres/executive/lockstep_scheduler.hpp"
#include "spheres/executive/sci_program.hpp"
#include "spheres/executive/vehicle.hpp"
#include "spheres/plant/plant.hpp"

using namespace spheres;

namespace {

/// A vehicle's hardware that records what the vehicle commands, and which events reach it, by ms.
class Recorder final : public hal::Hardware, public hal::HardwareListener {
 public:
  explicit Recorder(hal::Hardware& inner) : inner_(inner) {}
  hal::Micros now_us() const override { return inner_.now_us(); }
  void set_listener(hal::HardwareListener* l) override {
    listener_ = l;
    inner_.set_listener(l ? this : nullptr);
  }
  void set_valves(const hal::ValveCommand& c) override {
    valves[c.at_ms] = c.open_mask;
    inner_.set_valves(c);
  }
  void request_ir_flash() override {
    ++other[inner_.now_ms()];
    inner_.request_ir_flash();
  }
  bool radio_send(const hal::RadioPacket& p) override {
    ++other[inner_.now_ms()];
    return inner_.radio_send(p);
  }
  void on_imu(const hal::ImuSample& s) override {
    sensor.push_back(inner_.now_ms());
    listener_->on_imu(s);
  }
  void on_ir(const hal::IrEvent& e) override { listener_->on_ir(e); }
  void on_tof(const hal::TofFrame& f) override {
    sensor.push_back(inner_.now_ms());
    listener_->on_tof(f);
  }
  void on_radio(const hal::RadioPacket& p) override {
    radio.push_back(inner_.now_ms());
    listener_->on_radio(p);
  }
  std::map<hal::Millis, std::uint16_t> valves;  ///< commands issued, by ms
  std::map<hal::Millis, int> other;              ///< radio sends and IR flashes, by ms
  std::vector<hal::Millis> sensor, radio;        ///< event deliveries, by ms

 private:
  hal::Hardware& inner_;
  hal::HardwareListener* listener_ = nullptr;
};

struct Promise {
  hal::Millis reached = 0, next = 0, wake_until = 0;
  std::vector<hal::ValveCommand> valves;
};

void check_lookahead(const std::string& table, hal::Millis fly_ms) {
  const config::Node root = config::Node::load_file(test::config_table(table));
  exec::FlightSoftware flight(root);
  plant::Plant plant(plant::parse_plant_scenario(root));
  struct Link final : exec::GroundLink {
    plant::Plant* p = nullptr;
    bool send(const hal::RadioPacket& packet) override { return p->ground_send(packet); }
  } link;
  link.p = &plant;
  exec::GroundStation ground(flight.plan().ground(), link, flight.plan().participants());
  plant.set_ground_listener(&ground);
  struct Stepper final : hal::SteppedHardware {
    plant::Plant* p = nullptr;
    exec::GroundStation* g = nullptr;
    void step_1ms() override {
      p->step();
      g->tick(p->time());
    }
    hal::Millis now_ms() const override { return p->tick(); }
  } stepper;
  stepper.p = &plant;
  stepper.g = &ground;
  std::vector<std::unique_ptr<Recorder>> rec;
  std::vector<std::unique_ptr<exec::SciProgram>> programs;
  std::vector<std::unique_ptr<exec::Vehicle>> vehicles;
  std::vector<exec::VehicleTasks*> tasks;
  for (int id : flight.sphere_ids()) {
    rec.push_back(std::make_unique<Recorder>(plant.hardware(id)));
    programs.push_back(flight.make_program(id));
    vehicles.push_back(std::make_unique<exec::Vehicle>(flight.setup(id), *rec.back(), *programs.back()));
    tasks.push_back(vehicles.back().get());
  }
  exec::LockstepScheduler scheduler(stepper, tasks);
  std::vector<Promise> promises(vehicles.size());
  std::uint64_t promises_checked = 0, foreseen_commands = 0, windows_over_1ms = 0;
  scheduler.run(fly_ms, [&] {
    const hal::Millis now = plant.tick();  // every task of `now` has run
    for (std::size_t i = 0; i < vehicles.size(); ++i) {
      Promise& p = promises[i];
      Recorder& r = *rec[i];
      // The promise made at p.reached covers (p.reached, U): U is the first ms it does not cover.
      hal::Millis u = p.next;
      for (hal::Millis s : r.radio)
        if (s > p.reached) u = std::min(u, s + 1);
      for (hal::Millis s : r.sensor)
        if (s > p.reached && s < p.wake_until) u = std::min(u, s + 1);
      if (now < u && now > p.reached) {
        // `now` is covered: its commands are exactly the foreseen ones.
        const auto it = std::find_if(p.valves.begin(), p.valves.end(), [&](const hal::ValveCommand& c) { return c.at_ms == now; });
        const auto actual = r.valves.find(now);
        INFO("sphere " << i + 1 << " ms " << now << " promised at " << p.reached << " up to " << u);
        CHECK((it != p.valves.end()) == (actual != r.valves.end()));
        if (it != p.valves.end() && actual != r.valves.end()) CHECK(it->open_mask == actual->second);
        CHECK(r.other.count(now) == 0);
        if (it != p.valves.end()) ++foreseen_commands;
        ++promises_checked;
      }
      if (now + 1 >= u || now == 0) {  // a new promise (as the lockstep link asks for at its stops)
        p.reached = now;
        p.next = vehicles[i]->next_unforeseen_ms(now, scheduler.next_control_ms(i));
        REQUIRE(p.next > now);
        p.valves.assign(4096, hal::ValveCommand{});
        const std::size_t n = vehicles[i]->preview_valves(now, p.next, p.valves.data(), p.valves.size(), p.wake_until);
        p.valves.resize(n);
        if (p.next > now + 1) ++windows_over_1ms;
        r.sensor.clear();
        r.radio.clear();
      }
    }
    return false;
  });
  INFO(table << ": " << promises_checked << " ms checked, " << foreseen_commands << " foreseen valve commands");
  CHECK(promises_checked > static_cast<std::uint64_t>(fly_ms) / 2);  // most milliseconds are foreseen
  CHECK(foreseen_commands > 20);
  CHECK(windows_over_1ms > 100);
}

}  // namespace

TEST_CASE("what a vehicle foresees before it must run again is what it then commands", "[executive][lookahead]") {
  SECTION("example 3: three spheres, IR schedule, radio between spheres") { check_lookahead("example3_triangle.yaml", 40000); }
  SECTION("example 2: formation with state sharing") { check_lookahead("example2_formation.yaml", 60000); }
}
