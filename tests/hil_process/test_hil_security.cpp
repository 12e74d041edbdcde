// DDS Security with the HIL processes. While sphere_hil flies example 1 with
// --secure, an intruder participant in this test process (no certificate) subscribes to sphere
// 1's telemetry and status and writes valve commands (every valve open) for sphere 1 every 5 ms,
// guessing the seq the plant takes next from the executive's reports it hears:
// it must match nothing and take nothing, and the run's telemetry must be byte-identical to
// sphere_sim run (no command of it applied). Without --secure the same intruder hears telemetry
// within seconds, and its valve commands reach the plant and break the run: the secured checks
// can fail. A HIL program given --secure
// without a usable set exits 2 before starting anything.
#include <catch2/catch.hpp>

#include <filesystem>
#include <functional>
#include <thread>

#include "../hil/hil_fixtures.hpp"
#include "process.hpp"
#include "shm_cleanup.hpp"
#include "spheres/hil/participant.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres;
using namespace spheres::test;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kConfig = SPHERES_SOURCE_CONFIG_DIR;
const std::string kSim = SPHERE_SIM_EXE, kHil = SPHERE_HIL_EXE, kExec = SPHERE_EXEC_EXE, kPlant = SPHERE_PLANT_EXE,
                  kCtl = SPHERE_CTL_EXE;
constexpr auto kRunTimeout = std::chrono::milliseconds(180000);

std::string scratch(const std::string& name) { return ::spheres::test::scratch_dir("spheres_hil_security", name); }

/// What the intruder saw while `hil` ran (until it ended, or until `stop_when_heard` and it heard
/// telemetry).
struct Intrusion {
  int telemetry = 0, status = 0;
  int valves_matched_max = 0, telemetry_matched_max = 0;
  int commands_written = 0;
};

// The intruder's participant and endpoints exist before the session starts (`start` spawns it),
// so they are discovered while the session's nodes are still starting: a lockstep session flies
// example 1 in a quarter of a second, and an intruder created after it could miss it entirely.
Intrusion intrude(int domain, const std::function<Proc()>& start, Proc& hil, bool write_valves, bool stop_when_heard) {
  hil::ParticipantOptions po;
  po.domain_id = domain;
  po.name = "intruder";
  hil::Participant intruder(po);
  hil::Writer<hil::Stream::valves> valves(intruder, 1);
  // The executive's reports count the valve commands it sent (Report::valve_seq): the intruder
  // reads them to guess the seq the plant takes next. (Not the valve topic itself: its own writer
  // would match that reader and count as matched.)
  hil::Reader<hil::Stream::report> reports(intruder, 1);
  hil::Reader<hil::Stream::telemetry> telemetry(intruder, 1);
  hil::Reader<hil::Stream::status> status(intruder, 1);
  hil::wire::ValveCommand open_all;
  open_all.sphere(1);
  open_all.open_mask(0x0FFF);
  Intrusion seen;
  hil = start();
  const auto until = Clock::now() + kRunTimeout;
  std::uint32_t newest = 0;  // the newest count of the executive's valve commands heard
  while (!wait_for(hil, std::chrono::milliseconds(5)) && Clock::now() < until) {
    hil::wire::Report r;
    while (reports.take_one(r)) newest = std::max(newest, r.valve_seq());
    if (write_valves) {
      // The plant takes only the writer's next seq: the intruder guesses it, the next 20 after
      // the newest count it heard (an open session lets it hear them; a secure one does not).
      for (std::uint32_t k = 1; k <= 20; ++k) {
        open_all.seq(newest + k);
        valves.write(open_all);
        ++seen.commands_written;
      }
    }
    hil::wire::Telemetry t;
    while (telemetry.take_one(t)) ++seen.telemetry;
    hil::wire::Status st;
    while (status.take_one(st)) ++seen.status;
    seen.valves_matched_max = std::max(seen.valves_matched_max, valves.matched());
    seen.telemetry_matched_max = std::max(seen.telemetry_matched_max, telemetry.matched());
    if (stop_when_heard && seen.telemetry > 0) break;
  }
  return seen;
}

// Whether the secured sphere_ctl writing `err` gave up its first two participants (1.5 s and 3 s
// unjoined, hilnode::kSecureJoinAttempt) within 30 s.
bool gave_up_twice(const std::string& err) {
  const std::string said = "sphere_ctl: not joined after 3 s under DDS Security: starting over with a new participant";
  const auto t0 = Clock::now();
  while (read_file(err).find(said) == std::string::npos && Clock::now() - t0 < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return read_file(err).find(said) != std::string::npos;
}

}  // namespace

TEST_CASE("secure sessions: a participant without a certificate reads no telemetry and no valve command of it is applied",
          "[hil][process][security]") {
  const std::string base = scratch("intruder");
  const std::string table = kConfig + "/tests/example1_waypoints.yaml";
  const std::string set = base + "/set";
  REQUIRE(run({SPHERE_SECURITY_SCRIPT, set, "--quiet"}, base + "/set.out", base + "/set.err", kRunTimeout) == 0);
  REQUIRE(run({kSim, "run", table, "--out", base + "/sim", "--quiet"}, base + "/sim.out", base + "/sim.err", kRunTimeout) == 0);
  Proc hil;
  const Intrusion seen = intrude(
      143,
      [&] {
        return spawn({kHil, "run", table, "--out", base + "/hil", "--quiet", "--domain", "143", "--secure", "--security-dir", set},
                     base + "/hil.out", base + "/hil.err");
      },
      hil, true, false);
  const bool ended = wait_for(hil, std::chrono::milliseconds(15000));  // the intruder waited for it already
  stop_and_reap(hil);
  INFO(read_file(base + "/hil.err"));
  REQUIRE(ended);
  REQUIRE(hil.status == 0);
  INFO("intruder wrote " << seen.commands_written << " valve commands");
  CHECK(seen.commands_written >= 20 * 20);  // 20 guesses every 5 ms for the whole session (about 0.5 s at least)
  CHECK(seen.telemetry == 0);
  CHECK(seen.status == 0);
  CHECK(seen.valves_matched_max == 0);
  CHECK(seen.telemetry_matched_max == 0);
  // Nothing it sent was applied: the flight is the in-process one, byte for byte.
  const std::string f = "/sphere1_test1_1.csv";
  CHECK(read_file(base + "/sim" + f).size() > 1000);
  CHECK(read_file(base + "/hil" + f) == read_file(base + "/sim" + f));
}

TEST_CASE("without --secure the same intruder hears telemetry and its valve commands break the run (the secured check can fail)",
          "[hil][process][security]") {
  const std::string base = scratch("intruder_open");
  // A session that flies for seconds: example 1 is over in a third of a second in lockstep, and a
  // busy machine can take longer than that to match the intruder's endpoints.
  const std::string table = std::string(SPHERES_TEST_DATA_DIR) + "/hil_long_hold.yaml";
  SECTION("listening: matched, and telemetry within seconds") {
    Proc hil;
    const Intrusion seen = intrude(
        144,
        [&] {
          return spawn({kHil, "run", table, "--out", base + "/hil", "--quiet", "--domain", "144"}, base + "/hil.out",
                       base + "/hil.err");
        },
        hil, false, true);
    kill(hil.pid, SIGTERM);  // sphere_hil stops its children by PID
    CHECK(wait_for(hil, std::chrono::seconds(15)));
    stop_and_reap(hil);
    CHECK(seen.telemetry_matched_max >= 1);
    CHECK(seen.telemetry > 0);
  }
  SECTION("writing valve commands: matched by the plant, which takes them and fails the run") {
    Proc hil;
    const Intrusion seen = intrude(
        139,
        [&] {
          return spawn({kHil, "run", table, "--out", base + "/hil2", "--quiet", "--domain", "139"}, base + "/hil2.out",
                       base + "/hil2.err");
        },
        hil, true, false);
    const bool ended = wait_for(hil, std::chrono::milliseconds(15000));  // the intruder waited for it already
    stop_and_reap(hil);
    REQUIRE(ended);
    const std::string err = read_file(base + "/hil2.err");
    INFO(err);
    CHECK(seen.valves_matched_max >= 1);
    CHECK(hil.status != 0);
    CHECK(err.find("sphere 1 sent a valve command") != std::string::npos);
  }
  // The intruder's participant (this process's) sometimes leaves its own port segments and its
  // writer's data-sharing pool in /dev/shm when the session it wrote to failed under it (Fast DDS
  // 2.9; seen in about one run in ten, more often under ASan). Every process of the session has
  // ended and the intruder is gone, so whatever is left is no one's.
  hilnode::clean_stale_shm("/dev/shm", 0.0);
}

TEST_CASE("secure sessions: a sphere_ctl that cannot join starts over with new participants, and the session it joins flies",
          "[hil][process][security]") {
  // The start-over path of a secured ground (hilnode::kSecureJoinAttempt): sphere_ctl starts seconds
  // before the plant, so its first participants find no one and give way to new ones; the one
  // alive when the plant comes must join it, and the flight must be the in-process one.
  const std::string base = scratch("ctl_start_over");
  const std::string table = kConfig + "/tests/example1_waypoints.yaml";
  const std::string set = base + "/set";
  REQUIRE(run({SPHERE_SECURITY_SCRIPT, set, "--quiet"}, base + "/set.out", base + "/set.err", kRunTimeout) == 0);
  REQUIRE(run({kSim, "run", table, "--out", base + "/sim", "--quiet"}, base + "/sim.out", base + "/sim.err", kRunTimeout) == 0);
  hilnode::clean_stale_shm("/dev/shm", 0.0);
  const std::vector<std::string> wires = {"--domain", "157", "--secure", "--security-dir", set};
  auto with = [&](std::vector<std::string> a) {
    a.insert(a.end(), wires.begin(), wires.end());
    return a;
  };
  struct Procs {  // whatever a failed check leaves running: by PID only
    Proc ctl, plant, exec;
    ~Procs() {
      for (Proc* p : {&ctl, &exec, &plant}) kill_and_reap(*p);
    }
  } s;
  s.ctl = spawn(with({kCtl, "--script", table, "--wait-peers", "60"}), base + "/ctl.out", base + "/ctl.err");
  INFO(read_file(base + "/ctl.err"));
  REQUIRE(gave_up_twice(base + "/ctl.err"));  // two attempts gone
  REQUIRE(pid_alive(s.ctl.pid));
  s.plant = spawn(with({kPlant, table, "--out", base + "/hil"}), base + "/plant.out", base + "/plant.err");
  s.exec = spawn(with({kExec, table, "--sphere", "1"}), base + "/exec.out", base + "/exec.err");
  CHECK(wait_for(s.plant, kRunTimeout));
  CHECK(wait_for(s.exec, std::chrono::seconds(30)));
  CHECK(wait_for(s.ctl, std::chrono::seconds(30)));
  INFO(read_file(base + "/plant.err") << read_file(base + "/exec.err"));
  CHECK(s.plant.status == 0);
  CHECK(s.exec.status == 0);
  CHECK(s.ctl.status == 0);
  const std::string f = "/sphere1_test1_1.csv";
  CHECK(read_file(base + "/sim" + f).size() > 1000);
  CHECK(read_file(base + "/hil" + f) == read_file(base + "/sim" + f));
  CHECK(read_file(base + "/hil/summary.json").find("\"exit_code\": 0") != std::string::npos);
}

TEST_CASE("secure sessions, real time: a sphere_ctl that started over plays its script to the session it joins",
          "[hil][process][security]") {
  // The same start-over in real time (two spheres, tests/data/hil_rejoin.yaml: 8 s): the plant
  // gives the epoch only to a ground that joined and said it is ready, so the participants the
  // ground gave up on must not matter. Its tests begin at 1.5 s by the ground's begin_test: their
  // files are the proof that the ground's commands reached the spheres.
  const std::string base = scratch("ctl_start_over_realtime");
  const std::string table = std::string(SPHERES_TEST_DATA_DIR) + "/hil_rejoin.yaml";
  const std::string set = base + "/set";
  REQUIRE(run({SPHERE_SECURITY_SCRIPT, set, "--quiet"}, base + "/set.out", base + "/set.err", kRunTimeout) == 0);
  hilnode::clean_stale_shm("/dev/shm", 0.0);
  const std::vector<std::string> wires = {"--domain", "158", "--realtime", "--secure", "--security-dir", set};
  auto with = [&](std::vector<std::string> a) {
    a.insert(a.end(), wires.begin(), wires.end());
    return a;
  };
  struct Procs {  // whatever a failed check leaves running: by PID only
    Proc ctl, plant, exec1, exec2;
    ~Procs() {
      for (Proc* p : {&ctl, &exec1, &exec2, &plant}) kill_and_reap(*p);
    }
  } s;
  s.ctl = spawn(with({kCtl, "--script", table, "--wait-peers", "60"}), base + "/ctl.out", base + "/ctl.err");
  INFO(read_file(base + "/ctl.err"));
  REQUIRE(gave_up_twice(base + "/ctl.err"));
  s.plant = spawn(with({kPlant, table, "--out", base + "/hil"}), base + "/plant.out", base + "/plant.err");
  s.exec1 = spawn(with({kExec, table, "--sphere", "1"}), base + "/e1.out", base + "/e1.err");
  s.exec2 = spawn(with({kExec, table, "--sphere", "2"}), base + "/e2.out", base + "/e2.err");
  CHECK(wait_for(s.plant, std::chrono::seconds(60)));
  CHECK(wait_for(s.exec1, std::chrono::seconds(20)));
  CHECK(wait_for(s.exec2, std::chrono::seconds(20)));
  CHECK(wait_for(s.ctl, std::chrono::seconds(20)));
  INFO(read_file(base + "/plant.err") << read_file(base + "/e1.err") << read_file(base + "/e2.err"));
  CHECK(s.plant.status == 1);  // the tests outlast the 8 s duration limit, as the table means them to
  CHECK(s.ctl.status == 0);
  CHECK(read_file(base + "/plant.err").find("8.0 s flown") != std::string::npos);
  for (const char* f : {"/sphere1_test1_1.csv", "/sphere2_test1_1.csv"}) {
    INFO(f);
    CHECK(read_file(base + "/hil" + f).size() > 1000);  // begun by the ground's begin_test at 1.5 s
  }
}

TEST_CASE("secure sessions without a usable set: the HIL programs say so in one line and exit 2", "[hil][process][security]") {
  const std::string base = scratch("no_set");
  const std::string table = kConfig + "/tests/example1_waypoints.yaml";
  struct Case {
    std::vector<std::string> argv;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{kExec, table, "--sphere", "1", "--domain", "145", "--secure"}, "needs --security-dir"},
      {{kExec, table, "--sphere", "1", "--domain", "145", "--security-dir", base}, "needs --secure"},
      {{kExec, table, "--sphere", "1", "--domain", "145", "--secure", "--security-dir", base + "/none"}, "no such directory"},
      {{kPlant, table, "--out", base + "/out", "--domain", "145", "--secure", "--security-dir", base + "/none"},
       "no such directory"},
      {{kHil, "run", table, "--out", base + "/hil", "--domain", "145", "--secure", "--security-dir", base + "/none"},
       "no such directory"},
  };
  for (const Case& c : cases) {
    INFO(c.argv[0] << " ... " << c.argv.back());
    const int rc = run(c.argv, base + "/out.txt", base + "/err.txt", std::chrono::seconds(30));
    const std::string err = read_file(base + "/err.txt");
    INFO(err);
    CHECK(rc == 2);
    CHECK(err.find(c.says) != std::string::npos);
  }
  CHECK(!fs::exists(base + "/hil/summary.json"));
}
