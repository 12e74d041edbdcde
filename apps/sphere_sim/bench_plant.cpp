#include "bench_plant.hpp"

#include <algorithm>
#include <chrono>
#include <memory>
#include <cstdint>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "spheres/config/paths.hpp"
#include "spheres/math/quaternion.hpp"
#include "spheres/plant/plant.hpp"

namespace spheres::app {
namespace {

// Consumes events the way a flight computer would have to: touches every sample.
struct Sink : hal::HardwareListener {
  std::uint64_t imu = 0, tof = 0, ir = 0, radio = 0;
  double checksum = 0.0;
  void on_imu(const hal::ImuSample& s) override {
    ++imu;
    checksum += s.accel[0] + s.gyro[2];
  }
  void on_ir(const hal::IrEvent&) override { ++ir; }
  void on_tof(const hal::TofFrame& f) override {
    ++tof;
    checksum += f.tof[0][0][0];
  }
  void on_radio(const hal::RadioPacket&) override { ++radio; }
};

plant::PlantScenario make_scenario(int n) {
  plant::PlantScenario sc;
  sc.seed = 1;
  plant::load_plant_testbed(config::resolve("testbeds", "iss"), sc);
  plant::SphereSetup unit;
  plant::load_plant_vehicle(config::resolve("vehicles", "flight"), unit);
  const Vec3 places[3] = {{0.7, 1.0, 1.0}, {1.3, 1.0, 1.0}, {1.0, 1.4, 1.1}};
  for (int i = 0; i < n; ++i) {
    plant::SphereSetup s = unit;
    s.id = i + 1;
    s.initial.position = places[i];
    s.initial.rate = Vec3(0.0, 0.0, 0.05 * (i + 1));
    sc.spheres.push_back(s);
  }
  return sc;
}

// Station keeping for the bench's pattern: the thrust scatter makes the opposed pairs' forces
// cancel only on average, so over a few hundred seconds the spheres drift into the walls, and a
// body resting on a wall is ODE's to step (World::step), which is not the free flight the bench
// is for (500 s of the old pattern: 9,802 contact points, the figure 40 % lower). Every 100 ms a
// sphere more than 2 cm from its place, or drifting over 0.5 mm/s, fires the one thruster
// that best points along the velocity change wanted (its place at 1 mm/s at most, from the truth),
// for as long as that change needs (at most 20 ms), instead of the window's pair.
struct Correction {
  std::uint16_t mask = 0;
  std::int64_t ms = 0;
};
struct StationKeeper {
  std::vector<Vec3> places;
  const VehicleModel* vehicle = nullptr;
  Correction correction(std::size_t i, const plant::BodyState& truth) const {
    const Vec3 off = truth.position - places[i];
    Vec3 want = -0.05 * off;  // 1/s: back to the place in ~20 s
    if (want.norm() > 1e-3) want *= 1e-3 / want.norm();
    const Vec3 dv = want - truth.velocity;
    if (off.norm() < 0.02 && truth.velocity.norm() < 5e-4) return {};
    if (dv.norm() < 2e-4) return {};
    const Mat3 body_to_global = theta(truth.attitude).transpose();
    int best = 0;
    double best_cos = -2.0;
    for (int t = 0; t < kThrusterCount; ++t) {
      const double c = (body_to_global * vehicle->thrusters[static_cast<std::size_t>(t)].direction).dot(dv) / dv.norm();
      if (c > best_cos) best_cos = c, best = t;
    }
    const double accel = vehicle->thrust / vehicle->mass * best_cos;  // along dv [m/s²]
    if (accel <= 0.0) return {};
    const auto ms = static_cast<std::int64_t>(std::lround(dv.norm() / accel * 1e3));
    return {static_cast<std::uint16_t>(1U << best), std::clamp<std::int64_t>(ms, 1, 20)};
  }
};

nlohmann::json run_once(int n, double seconds, bool every_ms) {
  const plant::PlantScenario scenario = make_scenario(n);
  plant::Plant p(scenario);
  StationKeeper keeper;
  keeper.vehicle = &scenario.spheres[0].vehicle;
  for (const plant::SphereSetup& s : scenario.spheres) keeper.places.push_back(s.initial.position);
  std::vector<Sink> sinks(static_cast<std::size_t>(n));
  for (int id = 1; id <= n; ++id) p.hardware(id).set_listener(&sinks[static_cast<std::size_t>(id - 1)]);
  const std::int64_t steps = static_cast<std::int64_t>(seconds * 1000.0);
  // A hover-like thruster pattern: every 100 ms each sphere fires an opposed pair along x or z
  // (thrusters j and j + 6, Table 2.3: no net force or torque) for 20 ms and a torque couple about z (3 and 10,
  // or 9 and 4, alternating, so the spin does not grow) for 10 ms, so the thruster model always
  // has work and the bodies stay in free flight (only the thrust scatter moves them). Before, one
  // thruster of the "pair" fired alone: the spheres were pushed into the walls and the figure was
  // mostly ODE's contact solver.
  // Between the pattern's inputs the plant flies its quiet and busy spans as the lockstep has it
  // do (Plant::quiet_ms: no valve open or waiting, no flash ping or IMU sample due; Plant::busy_ms:
  // the same with valves open or commands queued, whose steady parts it coasts).
  std::int64_t quiet_ms = 0, busy_ms = 0;
  double farthest = 0.0;  // [m] from a sphere's place, at the 100 ms checks
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t k = 0; k < steps; ++k) {
    if (!every_ms && k % 100 != 0 && k % 125 != 0) {
      const std::int64_t next_input = std::min((k / 100 + 1) * 100, (k / 125 + 1) * 125);
      const std::int64_t q = std::min({p.quiet_ms(), next_input - k, steps - k});
      if (q > 0) {  // iterations k … k + q − 1 have no input
        p.step_quiet(q);
        quiet_ms += q;
        k += q - 1;
        continue;
      }
      const std::int64_t b = std::min({p.busy_ms(), next_input - k, steps - k});
      if (b > 0) {
        p.step_busy(b);
        busy_ms += b;
        k += b - 1;
        continue;
      }
    }
    if (k % 125 == 0) p.hardware(1).request_ir_flash();  // 8 Hz global updates
    if (k % 100 == 0) {
      for (int id = 1; id <= n; ++id) {
        const auto i = static_cast<std::size_t>(id - 1);
        constexpr unsigned kXzPairs[4] = {0, 1, 4, 5};  // 1/7, 2/8, 5/11, 6/12: none of the couple's
        const unsigned j = kXzPairs[(k / 100 + id) % 4];
        const auto pair = static_cast<std::uint16_t>((1U << j) | (1U << (j + 6)));
        const auto couple = static_cast<std::uint16_t>((k / 100) % 2 == 0 ? (1U << 2) | (1U << 9) : (1U << 8) | (1U << 3));
        const plant::BodyState& truth = p.truth(id);
        farthest = std::max(farthest, (truth.position - keeper.places[i]).norm());
        const Correction c = keeper.correction(i, truth);
        // The correcting thruster fires instead of the window's pair, which would give no force.
        const std::uint16_t main = c.ms > 0 ? c.mask : pair;
        const std::int64_t main_ms = c.ms > 0 ? c.ms : 20;
        std::int64_t changes[3] = {10, main_ms, 20};
        std::sort(std::begin(changes), std::end(changes));
        hal::Hardware& hw = p.hardware(id);
        hw.set_valves({k, static_cast<std::uint16_t>(main | couple)});
        for (std::size_t c_i = 0; c_i < 3; ++c_i) {
          const std::int64_t t = changes[c_i];
          if (c_i > 0 && t == changes[c_i - 1]) continue;
          hw.set_valves({k + t, static_cast<std::uint16_t>((t < 10 ? couple : 0U) | (t < main_ms ? main : 0U))});
        }
      }
    }
    p.step();
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::uint64_t imu = 0, tof = 0;
  double checksum = 0.0;  // what the sinks saw and where the spheres ended: equal with --every-ms
  for (const Sink& s : sinks) {
    imu += s.imu;
    tof += s.tof;
    checksum += s.checksum;
  }
  for (int id = 1; id <= n; ++id) checksum += p.truth(id).position.sum() + p.truth(id).attitude.v.sum();
  return {{"spheres", n},
          {"sim_seconds", seconds},
          {"wall_seconds", wall},
          {"speedup", seconds / wall},
          {"wall_us_per_sim_second", wall / seconds * 1e6},
          {"imu_samples", imu},
          {"quiet_ms", quiet_ms},
          {"busy_ms", busy_ms},
          {"busy_coasted_ms", p.counters().busy_coasted_steps},
          {"checksum", checksum},
          {"tof_frames", tof},
          {"contacts", p.world().contacts()},
          {"farthest_from_place_m", farthest},
          {"receptions", p.ultrasound().receptions()}};
}

// The host steals the CPU now and then (MACHINE.md): the best of three runs is the figure, the
// others are reported too.
nlohmann::json run_case(int n, double seconds, bool every_ms) {
  nlohmann::json best;
  std::vector<double> walls;
  for (int rep = 0; rep < 3; ++rep) {
    nlohmann::json r = run_once(n, seconds, every_ms);
    walls.push_back(r["wall_seconds"].get<double>());
    if (best.is_null() || r["wall_seconds"].get<double>() < best["wall_seconds"].get<double>()) best = r;
  }
  best["wall_seconds_all_runs"] = walls;
  return best;
}

}  // namespace

double plant_speedup(int spheres, double seconds, bool every_ms) {
  return run_case(spheres, seconds, every_ms)["speedup"].get<double>();
}

int bench_plant(const BenchPlantOptions& o) {
  std::vector<int> cases = o.spheres ? std::vector<int>{*o.spheres} : std::vector<int>{1, 3};
  nlohmann::json all = nlohmann::json::array();
  for (int n : cases) {
    nlohmann::json r = run_case(n, o.seconds, o.every_ms);
    if (!o.json)
      fmt::print("plant, {} sphere{}: {:.0f} s simulated in {:.3f} s wall = {:.0f}x real time "
                 "({:.0f} us per simulated second; {} IMU samples, {} ToF frames, {} receptions, {} contact points, {:.3f} m at most "
                 "from a place; {} ms in quiet spans, {} in busy spans of which {} coasted)\n",
                 n, n > 1 ? "s" : "", o.seconds, r["wall_seconds"].get<double>(), r["speedup"].get<double>(),
                 r["wall_us_per_sim_second"].get<double>(), r["imu_samples"].get<std::uint64_t>(),
                 r["tof_frames"].get<std::uint64_t>(), r["receptions"].get<std::uint64_t>(),
                 r["contacts"].get<std::uint64_t>(), r["farthest_from_place_m"].get<double>(), r["quiet_ms"].get<std::int64_t>(),
                 r["busy_ms"].get<std::int64_t>(), r["busy_coasted_ms"].get<std::uint64_t>());
    all.push_back(r);
  }
  if (o.json) fmt::print("{}\n", (o.spheres ? all[0] : all).dump(2));
  return 0;
}

void add_bench_plant_command(CLI::App& bench, Action& action) {
  auto* cmd = bench.add_subcommand("plant", "Wall time per simulated second of the plant, sensors at full rate");
  auto opt = std::make_shared<BenchPlantOptions>();
  auto n = std::make_shared<int>(0);
  auto* spheres_opt = cmd->add_option("--spheres", *n, "1, 2 or 3 (default: run 1 and 3)")->check(CLI::Range(1, 3));
  cmd->add_option("--seconds", opt->seconds, "simulated seconds per case")->check(CLI::Range(0.1, 36000.0));
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->add_flag("--every-ms", opt->every_ms, "step every millisecond (Plant::step), no quiet spans between the inputs");
  cmd->callback([&action, opt, n, spheres_opt] {
    action = [opt, n, spheres_opt] {
      if (*spheres_opt) opt->spheres = *n;
      return bench_plant(*opt);
    };
  });
}

}  // namespace spheres::app
