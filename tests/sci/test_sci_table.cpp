// Maneuver tables: the two reference examples, repeat expansion, ${...} expressions, maneuver
// references, the printed plan, the runner and the housekeeping maneuvers.
#include <algorithm>
#include <filesystem>

#include "sci_fixtures.hpp"
#include "spheres/plant/scenario.hpp"
#include "spheres/config/overrides.hpp"
#include "../support/config_error.hpp"

using namespace spheres;
using namespace spheres::test;

namespace {

sci::Plan load(const std::string& path, Builtins& b, sci::PluginLoader& loader) {
  return sci::load_table(path, b.registry, loader);
}

sci::Plan load_text(const std::string& text, Builtins& b, sci::PluginLoader& loader, const std::string& name = "t.yaml") {
  test::TempFile f(name, text);
  return sci::load_table(f.path(), b.registry, loader);
}

const sci::ParamValues& params(const sci::ManeuverPlan& m, const std::string& module, int nth = 0) {
  for (const sci::ModuleSpec& s : m.modules)
    if (s.name == module && nth-- == 0) return s.params;
  FAIL("no module " << module << " in maneuver " << m.number);
  throw std::logic_error("unreachable");
}

std::vector<std::string> module_names(const sci::ManeuverPlan& m) {
  std::vector<std::string> out;
  for (const auto& s : m.modules) out.push_back(s.name);
  return out;
}

/// Flies one sphere's test 1 with minimal housekeeping (B.3.6 order) on the ideal plant.
struct SoloFlight {
  std::vector<std::pair<int, double>> ends;  // (maneuver, maneuver time at termination)
  bool done = false;
  State final_state;
};
SoloFlight fly_solo(const sci::Plan& plan, const State& start, double limit, sci::ContractLog* log) {
  sci::ManeuverRunner runner(plan, 1);
  runner.set_contract_log(log);
  IdealPlant plant(flight(), start);
  FakeSphere s;
  s.period = 1.0 / plan.sphere(1)->init.control_frequency;
  SoloFlight f;
  runner.start(1, 1);
  while (s.test_time < limit) {
    s.estimate = plant.state();
    runner.step(s.inputs(), s.out);
    plant.fly(s.out.on_times_ms, static_cast<int>(std::lround(s.period * 1000)));
    if (s.out.terminate) {
      f.ends.emplace_back(runner.maneuver(), s.maneuver_time);
      const int next = runner.next_after(s.out, s.shared);
      if (next == sci::kTestDone) {
        f.done = true;
        break;
      }
      runner.start(1, next);
      s.new_maneuver(next);
      s.test_time += s.period;
    } else {
      s.advance();
    }
  }
  f.final_state = plant.state();
  return f;
}

}  // namespace

TEST_CASE("example 1 (4.4.1) loads as three waypoint maneuvers", "[sci][table][example]") {
  Builtins b;
  sci::PluginLoader loader;
  const sci::Plan plan = load(config_dir() + "/tests/example1_waypoints.yaml", b, loader);
  REQUIRE(plan.name() == "example1-waypoints");
  REQUIRE(plan.spheres().size() == 1);
  const sci::SpherePlan& s = plan.spheres()[0];
  REQUIRE(s.id == 1);
  REQUIRE(s.pads_master);
  REQUIRE(s.init.control_frequency == 10);
  REQUIRE((*s.init.position - Vec3(1, 1, 1)).norm() == 0.0);
  REQUIRE(plan.ground().size() == 3);
  REQUIRE(plan.ground()[2].cmd == sci::GroundCommandType::BeginTest);
  REQUIRE(plan.ground()[2].test == 1);
  REQUIRE(plan.ground()[2].at == 5.0);
  const sci::TestPlan& t = *s.test(1);
  REQUIRE(t.maneuvers.size() == 3);
  const std::vector<std::string> seq = {"regulate_specified", "control_attitude_nlpd", "control_position_pd", "mix_simple"};
  for (const auto& m : t.maneuvers) REQUIRE(std::equal(seq.begin(), seq.end(), module_names(m).begin()));
  REQUIRE(params(t.maneuvers[0], "terminate_hold_pos").real("threshold") == 0.02);   // 2.0 cm
  REQUIRE(params(t.maneuvers[0], "terminate_hold_pos").real("hold_time") == 3.0);
  REQUIRE(params(t.maneuvers[1], "terminate_elapsed").real("time") == 10.0);
  REQUIRE(params(t.maneuvers[2], "terminate_hold_pos").real("threshold") == 0.01);   // 1.0 cm
  REQUIRE((params(t.maneuvers[2], "regulate_specified").vec3("position") - Vec3(1.10, 0.80, 0.90)).norm() < 1e-15);
  // 90° about z (the reference's text; its code passes (0, 0, 1, 0)): [0, 0, sin 45°, cos 45°].
  const Quaternion q90 = params(t.maneuvers[1], "regulate_specified").quaternion("quaternion");
  REQUIRE(rotation_angle(q90) == Approx(kPi / 2));
  REQUIRE(q90.q3() == Approx(std::sqrt(0.5)));
  REQUIRE(params(t.maneuvers[0], "mix_simple").integer("min_pulse_ms") == 15);
}

TEST_CASE("example 1 flies to completion on an ideal plant", "[sci][table][example][loop]") {
  Builtins b;
  sci::PluginLoader loader;
  const sci::Plan plan = load(config_dir() + "/tests/example1_waypoints.yaml", b, loader);
  State start = at(Vec3(0.95, 1.05, 1.0));  // true_initial_state
  sci::ContractLog log;
  const SoloFlight f = fly_solo(plan, start, 200.0, &log);
  REQUIRE(log.empty());
  REQUIRE(f.done);
  REQUIRE(f.ends.size() == 3);
  REQUIRE(f.ends[0].first == 1);
  REQUIRE(f.ends[0].second >= 3.0);
  REQUIRE(f.ends[1].first == 2);
  REQUIRE(f.ends[1].second == Approx(10.0).margin(1e-6));
  REQUIRE(f.ends[2].first == 3);
  REQUIRE(f.ends[2].second >= 2.0);
  REQUIRE((f.final_state.position - Vec3(1.10, 0.80, 0.90)).norm() <= 0.011);
  const Quaternion q90(0, 0, std::sqrt(0.5), std::sqrt(0.5));
  REQUIRE(rotation_angle(compose(q90, inverse(f.final_state.attitude))) < 0.15);
}

TEST_CASE("example 2 (4.4.2) expands to 12 maneuvers per sphere with six follower gains", "[sci][table][example]") {
  Builtins b;
  sci::PluginLoader loader;
  const sci::Plan plan = load(config_dir() + "/tests/example2_formation.yaml", b, loader);
  REQUIRE(plan.participants() == 0b110);
  REQUIRE(plan.pads_master() == 1);
  const sci::TestPlan& leader = *plan.sphere(1)->test(1);
  const sci::TestPlan& follower = *plan.sphere(2)->test(1);
  REQUIRE(leader.maneuvers.size() == 12);    // 2 * NUM_GAINS
  REQUIRE(follower.maneuvers.size() == 12);
  for (int k = 1; k <= 12; ++k) {
    const auto& l = *leader.maneuver(k);
    const auto& f = *follower.maneuver(k);
    INFO("maneuver " << k);
    REQUIRE(l.number == k);
    if (k % 2) {  // odd: regulation, synchronised by wait_for_all
      REQUIRE(module_names(l).back() == "wait_for_all");
      REQUIRE(module_names(f).back() == "wait_for_all");
      REQUIRE(params(l, "regulate_polar").real("angle") == 0.0);
      REQUIRE(params(f, "regulate_polar").real("angle") == Approx(kPi));
      REQUIRE(params(l, "terminate_hold_vel").real("threshold") == 0.005);  // 0.5 cm/s
      REQUIRE(params(f, "terminate_hold_vel").real("threshold") == 0.004);  // 0.4 cm/s
    } else {      // even: the 72 s formation rotation
      REQUIRE(params(l, "circle_z").real("period") == 72.0);
      REQUIRE(params(l, "circle_z").real("radius") == 0.5);
      REQUIRE(params(l, "terminate_elapsed").real("time") == 72.0);
      REQUIRE(params(f, "circle_z_lag").real("lag_angle") == Approx(kPi));
      REQUIRE(params(f, "circle_z_lag").integer("leader") == 1);
      // posGain = (maneuverNum/2 − 1)·DELTA_GAIN + FIRST_GAIN, with FIRST_GAIN = 0
      REQUIRE(params(f, "control_position_pd").real("gain_pos") == Approx(0.4 * (k / 2 - 1)).margin(1e-12));
    }
    REQUIRE(module_names(l).front() == "telemetry");  // telemetry(DATA_POS, SAT2) every maneuver
    REQUIRE(params(l, "telemetry").integers("to") == std::vector<int>{2});
  }
  REQUIRE(follower.maneuver(12)->name == "follower circle, gain_pos 2");
  REQUIRE(leader.maneuver(3)->bindings == std::vector<std::pair<std::string, double>>{{"k", 1.0}});
}

TEST_CASE("example 2 flies: wait_for_all starts every rotation on both spheres together", "[sci][table][example][loop][radio]") {
  Builtins b;
  sci::PluginLoader loader;
  const sci::Plan plan = load(config_dir() + "/tests/example2_formation.yaml", b, loader);
  sci::ManeuverRunner r1(plan, 1), r2(plan, 2);
  sci::ManeuverRunner* runners[2] = {&r1, &r2};
  IdealPlant p1(flight(), at(Vec3(1.45, 1.05, 1.0), Quaternion(0, 0, 1, 0)));
  IdealPlant p2(flight(), at(Vec3(0.55, 0.95, 1.0)));
  IdealPlant* plants[2] = {&p1, &p2};
  FakeSphere s1, s2;
  FakeSphere* spheres[2] = {&s1, &s2};
  s1.id = 1;
  s2.id = 2;
  sci::ContractLog log;
  std::vector<std::pair<int, double>> starts[2];
  bool done[2] = {false, false};
  double worst_leader_error = 0.0, worst_follower_error_last_gain = 0.0;
  for (int i = 0; i < 2; ++i) {
    spheres[i]->pads_master = plan.pads_master();
    spheres[i]->shared.participants = plan.participants();
    runners[i]->set_contract_log(&log);
    runners[i]->start(1, 1);
    starts[i].emplace_back(1, 0.0);
  }
  for (int step = 0; step < 15000 && !(done[0] && done[1]); ++step) {
    bool terminated[2] = {false, false};
    for (int i = 0; i < 2; ++i) {
      if (done[i]) continue;
      FakeSphere& s = *spheres[i];
      s.estimate = plants[i]->state();
      runners[i]->step(s.inputs(), s.out);
      plants[i]->fly(s.out.on_times_ms, 100);
      terminated[i] = s.out.terminate;
      const int m = runners[i]->maneuver();
      if (m % 2 == 0 && s.maneuver_time > 15.0) {  // rotation, after the transient
        const double e = s.out.error.position.norm();
        if (i == 0) worst_leader_error = std::max(worst_leader_error, e);
        if (i == 1 && m == 12) worst_follower_error_last_gain = std::max(worst_follower_error_last_gain, e);
      }
    }
    deliver(s1, {&s2});
    deliver(s2, {&s1});
    for (int i = 0; i < 2; ++i) {
      if (done[i]) continue;
      FakeSphere& s = *spheres[i];
      s.test_time += s.period;
      if (!terminated[i]) {
        s.maneuver_time += s.period;
        continue;
      }
      const int next = runners[i]->next_after(s.out, s.shared);
      if (next == sci::kTestDone) {
        done[i] = true;
        continue;
      }
      runners[i]->start(1, next);
      s.new_maneuver(next);
      starts[i].emplace_back(next, s.test_time);
    }
  }
  INFO("leader ended at maneuver " << r1.maneuver() << ", follower at " << r2.maneuver());
  REQUIRE(done[0]);
  REQUIRE(done[1]);
  REQUIRE(log.empty());
  REQUIRE(starts[0].size() == 12);
  REQUIRE(starts[1].size() == 12);
  for (std::size_t k = 0; k < 12; ++k) {
    INFO("maneuver " << k + 1);
    REQUIRE(starts[0][k].first == static_cast<int>(k + 1));
    REQUIRE(starts[1][k].first == static_cast<int>(k + 1));
    if (k % 2 == 1) REQUIRE(starts[0][k].second == Approx(starts[1][k].second).margin(1e-9));  // synchronised
  }
  REQUIRE(worst_leader_error < 0.05);
  REQUIRE(worst_follower_error_last_gain < 0.06);
}

TEST_CASE("repeat blocks expand in order, nested, with values, count and ${...} expressions", "[sci][table]") {
  Builtins b;
  sci::PluginLoader loader;
  const sci::Plan plan = load_text(R"(format: spheres/1
name: repeats
spheres:
  - id: 1
    tests:
      - test: 3
        maneuvers:
          - name: first
            sequence: [terminate_nreps: {count: 1}]
          - repeat: {for: a, values: [1, "${2*2}"]}
            maneuvers:
              - repeat: {for: b, count: 2}
                maneuvers:
                  - name: "m a=${a} b=${b}"
                    sequence:
                      - terminate_elapsed: {time: "${a * 10 + b}"}
          - name: last
            sequence: [terminate_nreps: {count: "${sqrt(16)}"}]
)", b, loader);
  const sci::TestPlan& t = *plan.sphere(1)->test(3);
  REQUIRE(t.maneuvers.size() == 6);
  const std::vector<std::string> names = {"first", "m a=1 b=0", "m a=1 b=1", "m a=4 b=0", "m a=4 b=1", "last"};
  const std::vector<double> times = {10, 11, 40, 41};
  for (std::size_t k = 0; k < 6; ++k) {
    REQUIRE(t.maneuvers[k].number == static_cast<int>(k + 1));
    REQUIRE(t.maneuvers[k].name == names[k]);
    if (k >= 1 && k <= 4) REQUIRE(params(t.maneuvers[k], "terminate_elapsed").real("time") == times[k - 1]);
  }
  REQUIRE(params(t.maneuvers[5], "terminate_nreps").integer("count") == 4);
  REQUIRE(t.maneuvers[4].bindings == std::vector<std::pair<std::string, double>>{{"a", 4.0}, {"b", 1.0}});
  REQUIRE(plan.sphere(1)->init.control_frequency == sci::kDefaultControlFrequency);
  REQUIRE(plan.sphere(1)->pads_master);  // the only sphere
}

TEST_CASE("flow-control targets by number, by name and next, also in another sphere's test", "[sci][table]") {
  Builtins b;
  sci::PluginLoader loader;
  const sci::Plan plan = load_text(R"(format: spheres/1
name: refs
spheres:
  - id: 1
    pads_master: true
    tests:
      - test: 1
        maneuvers:
          - name: start
            sequence:
              - terminate_nreps: {count: 1}
              - goto_maneuver: {maneuver: end}
              - send_terminate: {sphere: 2, maneuver: b2, delay: 0.5, when: terminate}
          - name: middle
            sequence: [terminate_nreps: {count: 1}, goto_maneuver: {maneuver: next}]
          - name: end
            sequence: [terminate_nreps: {count: 1}, goto_maneuver: {maneuver: 2}, force_next: {sphere: 2, maneuver: 3, when: start}]
  - id: 2
    tests:
      - test: 1
        maneuvers:
          - {name: b1, sequence: [terminate_commanded]}
          - {name: b2, sequence: [terminate_commanded]}
          - {name: b3, sequence: [terminate_commanded]}
)", b, loader);
  const sci::TestPlan& t = *plan.sphere(1)->test(1);
  REQUIRE(params(t.maneuvers[0], "goto_maneuver").maneuver("maneuver") == 3);
  REQUIRE(params(t.maneuvers[0], "send_terminate").maneuver("maneuver") == 2);
  REQUIRE(params(t.maneuvers[0], "send_terminate").text("maneuver") == "b2");
  REQUIRE(params(t.maneuvers[1], "goto_maneuver").maneuver("maneuver") == sci::kNextManeuver);
  REQUIRE(params(t.maneuvers[2], "goto_maneuver").maneuver("maneuver") == 2);
  REQUIRE(params(t.maneuvers[2], "force_next").maneuver("maneuver") == 3);

  // The runner follows them: 1 → goto end (3) → goto 2 → next (3) → ... test done after 3 with next.
  sci::ManeuverRunner runner(plan, 1);
  FakeSphere s;
  s.shared.participants = 0b110;
  std::vector<int> order;
  runner.start(1, 1);
  for (int k = 0; k < 4; ++k) {
    order.push_back(runner.maneuver());
    runner.step(s.inputs(), s.out);
    REQUIRE(s.out.terminate);
    const int next = runner.next_after(s.out, s.shared);
    if (next == sci::kTestDone) break;
    runner.start(1, next);
  }
  REQUIRE(order == std::vector<int>{1, 3, 2, 3});
}

TEST_CASE("the SCI loader and the plant reader refuse the same misspelt keys and pass each other's", "[sci][table]") {
  const std::string table = config_dir() + "/tests/example1_waypoints.yaml";
  // Each reader passes the keys only the other reads: example 1 has ground/spheres[].tests (the
  // SCI's) and true_initial_state/simulation (the plant's); both read it whole.
  {
    Builtins b;
    sci::PluginLoader loader;
    REQUIRE_NOTHROW(load(table, b, loader));
    REQUIRE_NOTHROW(plant::load_plant_scenario(table));
  }
  for (const char* key : {"spheres[0].tets", "simulatoin"}) {
    INFO(key);
    const config::Node root = config::Node::load_file(table);
    config::apply_overrides(root, {config::parse_override(std::string(key) + "=1")});
    Builtins b;
    sci::PluginLoader loader;
    const auto sci_error = expect_config_error([&] { sci::parse_table(root, b.registry, loader); });
    const auto plant_error = expect_config_error([&] { plant::parse_plant_scenario(root); });
    CHECK(sci_error.message() == plant_error.message());  // one list of keys: the same refusal and hint
    CHECK_THAT(sci_error.message(), Catch::Contains("unknown key"));
  }
}

TEST_CASE("every shipped table in config/tests loads", "[sci][table][example]") {
  int tables = 0;
  for (const auto& entry : std::filesystem::directory_iterator(config_dir() + "/tests")) {
    if (entry.path().extension() != ".yaml") continue;
    INFO(entry.path());
    Builtins b;
    sci::PluginLoader loader;
    const sci::Plan plan = load(entry.path().string(), b, loader);
    REQUIRE(!plan.spheres().empty());
    ++tables;
  }
  REQUIRE(tables >= 2);
}

TEST_CASE("describe prints the expanded plan with resolved parameters", "[sci][table]") {
  Builtins b;
  sci::PluginLoader loader;
  const std::string text = sci::describe(load(config_dir() + "/tests/example2_formation.yaml", b, loader));
  for (const char* needle :
       {"plan 'example2-formation'", "sphere 1 (PADS master): control frequency 10 Hz", "sphere 2: control frequency 10 Hz",
        "test 1: 12 maneuvers", "maneuver 12 'follower circle, gain_pos 2' (with k = 5)",
        "circle_z_lag (command)  radius=0.5 m  center=[1, 1, 1] m  lag_angle=3.141592654 rad  leader=1",
        "control_position_pd (controller)  gain_pos=2 N/m  gain_vel=4 N s/m  enable_pos=[true, true, true]",
        "wait_for_all (flow control)  delay=1 s", "telemetry (data sharing)  to=[2]  period=0 s", "5 s  begin_test 1"}) {
    INFO(needle);
    REQUIRE(text.find(needle) != std::string::npos);
  }
}

TEST_CASE("housekeeping maneuvers: station keeping holds, null residual velocity ends in time", "[sci][runner][loop]") {
  Builtins b;
  sci::Maneuver keep = sci::make_station_keeping(b.registry);
  REQUIRE(keep.size() == 4);
  REQUIRE(keep.module_name(0) == "regulate");
  REQUIRE(keep.module_name(3) == "mix_simple");
  sci::Maneuver null_v = sci::make_null_velocity(b.registry);
  REQUIRE(null_v.size() == 6);
  REQUIRE(null_v.module_name(4) == "terminate_hold_vel");
  REQUIRE(null_v.module_name(5) == "terminate_elapsed");

  // Station keeping from a drift of 3 cm/s: stays within 10 cm of where it was enabled.
  {
    State start = at(Vec3(1, 1, 1));
    start.velocity = Vec3(0.03, -0.02, 0.0);
    IdealPlant plant(flight(), start);
    FakeSphere s;
    keep.reset();
    double worst = 0.0;
    for (int k = 0; k < 600; ++k) {
      s.estimate = plant.state();
      s.run(keep);
      REQUIRE_FALSE(s.out.terminate);
      plant.fly(s.out.on_times_ms, 100);
      worst = std::max(worst, (plant.state().position - Vec3(1, 1, 1)).norm());
      s.advance();
    }
    REQUIRE(worst < 0.10);
    REQUIRE((plant.state().position - Vec3(1, 1, 1)).norm() < 0.03);
    REQUIRE(plant.state().velocity.norm() < 0.01);
  }
  // Null residual velocity: ends through terminate_hold_vel (below 1 cm/s for 2 s) before the
  // 10 s timeout; with hardly any thrust it ends at the timeout (4.2.4 rule 3).
  for (const bool weak : {false, true}) {
    VehicleModel v = flight();
    if (weak) v.thrust = 1e-4;
    State start = at(Vec3(1, 1, 1));
    start.velocity = Vec3(0.04, 0.0, 0.02);
    IdealPlant plant(v, start);
    FakeSphere s;
    s.vehicle = &v;
    null_v.reset();
    double ended = -1.0;
    for (int k = 0; k < 200 && ended < 0; ++k) {
      s.estimate = plant.state();
      s.run(null_v);
      if (s.out.terminate) ended = s.maneuver_time;
      plant.fly(s.out.on_times_ms, 100);
      s.advance();
    }
    INFO((weak ? "weak thrusters" : "nominal"));
    if (weak) {
      REQUIRE(ended == Approx(10.0).margin(1e-6));
    } else {
      REQUIRE(ended >= 2.0);
      REQUIRE(ended < 10.0);
      REQUIRE(plant.state().velocity.norm() <= 0.01);
    }
  }
}
