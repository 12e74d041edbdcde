// Liveliness and faults of the HIL processes, each process started and stopped
// by its PID: kill -9 of one sphere_exec in lockstep ends the run with a clear message and exit 1
// (never a hang; the lockstep judges heartbeats with a 2 s lease, its processes being busy); in real time the other sphere's sys.fAlive and the plant's valve watchdog see it
// within 500 ms and a restarted executive rejoins powered off and takes a power on; kill -9 of the
// plant makes every executive close its valves, say so and exit non-zero; what a killed process
// left in /dev/shm is cleaned at the next start. Bounds on the timings measured here are the
// required figures (lease 300 ms + one 100 ms status period), not speed claims.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <memory>

#include "../hil/hil_fixtures.hpp"
#include "process.hpp"
#include "shm_cleanup.hpp"
#include "spheres/executive/telemetry.hpp"
#include "spheres/hil/participant.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres;
using namespace spheres::test;

namespace {

const std::string kData = SPHERES_TEST_DATA_DIR;
const std::string kConfig = SPHERES_SOURCE_CONFIG_DIR;
const std::string kPlant = SPHERE_PLANT_EXE, kExec = SPHERE_EXEC_EXE, kCtl = SPHERE_CTL_EXE;
using Clock = std::chrono::steady_clock;

std::string scratch(const std::string& name) { return ::spheres::test::scratch_dir("spheres_hil_faults", name); }

/// Polls `f` every 5 ms for up to `timeout`; the time it took, or -1 s.
template <class F>
double seconds_until(F f, std::chrono::milliseconds timeout) {
  const auto t0 = Clock::now();
  while (Clock::now() - t0 < timeout) {
    if (f()) return std::chrono::duration<double>(Clock::now() - t0).count();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return -1.0;
}

bool contains(const std::string& file, const std::string& text) { return read_file(file).find(text) != std::string::npos; }

struct Session {
  std::string dir;
  std::vector<Proc*> all;
  Proc plant, exec1, exec2, ctl;
  ~Session() {  // whatever a failed check left running: by PID only
    for (Proc* p : all) kill_and_reap(*p);
  }
  // transport "udp": the wires on 127.0.0.1 instead of shared memory (see the lockstep kill test).
  // security_set: --secure with that set (DDS Security); "" none.
  // ctl_now false: sphere_ctl waits for start_ctl(). The plant gives the epoch only once the ground
  // says it is ready, so until then the joined executives wait, idle, for the flight to start.
  std::vector<std::string> ctl_argv;
  void start(const std::string& table, int domain, bool realtime, int spheres, const std::string& transport = "shm",
             const std::string& security_set = "", bool ctl_now = true) {
    hilnode::clean_stale_shm("/dev/shm", 0.0);  // as sphere_hil (or sphere_plant --clean-shm) does first
    const std::string d = std::to_string(domain);
    std::vector<std::string> rt;
    if (realtime) rt.push_back("--realtime");
    rt.push_back("--transport");
    rt.push_back(transport);
    if (!security_set.empty()) rt.insert(rt.end(), {"--secure", "--security-dir", security_set});
    auto with = [&](std::vector<std::string> a) {
      a.insert(a.end(), rt.begin(), rt.end());
      return a;
    };
    plant = spawn(with({kPlant, table, "--out", dir + "/out", "--domain", d}), dir + "/plant.out", dir + "/plant.err");
    exec1 = spawn(with({kExec, table, "--sphere", "1", "--domain", d}), dir + "/e1.out", dir + "/e1.err");
    if (spheres > 1) exec2 = spawn(with({kExec, table, "--sphere", "2", "--domain", d}), dir + "/e2.out", dir + "/e2.err");
    ctl_argv = with({kCtl, "--script", table, "--domain", d});
    all = {&plant, &exec1, &exec2, &ctl};
    if (ctl_now) start_ctl();
  }
  void start_ctl() { ctl = spawn(ctl_argv, dir + "/ctl.out", dir + "/ctl.err"); }
};

}  // namespace

TEST_CASE("kill -9 of one sphere_exec in lockstep ends the run with a clear message and exit 1", "[hil][process][faults]") {
  // Over UDP on 127.0.0.1: Fast DDS 2.9's shared-memory transport lets a process killed while it
  // holds a port's segment mutex abort its peers (boost::interprocess_exception "owner died
  // without unlocking", seen twice in CI in this very test, where the executive writes every
  // millisecond). The real-time kill of an executive too (below: over shared memory 2 of 35 runs
  // under ASan stalled the other executive and the plant for seconds); the plant's kill stays on
  // shared memory (every executive ends then anyway).
  const auto before = fastdds_shm_files();
  Session s;
  s.dir = scratch("lockstep_kill");
  s.start(kConfig + "/tests/example2_formation.yaml", 110, false, 2, "udp");
  // Under way: the plant is past its first seconds of flight (its progress is in the CSVs).
  REQUIRE(seconds_until([&] { return fs::exists(s.dir + "/out/sphere1_test1_1.csv"); }, std::chrono::seconds(30)) >= 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(s.exec1.pid, SIGKILL);
  REQUIRE(wait_for(s.exec1, std::chrono::seconds(5)));
  const auto t0 = Clock::now();
  const bool plant_ended = wait_for(s.plant, std::chrono::seconds(15));
  const double plant_s = std::chrono::duration<double>(Clock::now() - t0).count();
  INFO(read_file(s.dir + "/plant.err"));
  REQUIRE(plant_ended);
  CHECK(s.plant.status == 1);
  CHECK(plant_s < 8.0);  // the lockstep lease (2 s, heartbeat.hpp) and 1 s for the others' last words
  CHECK(contains(s.dir + "/plant.err", "sphere 1's executive vanished"));
  CHECK(contains(s.dir + "/out/summary.json", "\"exit_code\": 1"));
  // The others end on their own once the plant is gone (the end of the run, or its heartbeat).
  CHECK(wait_for(s.exec2, std::chrono::seconds(15)));
  CHECK(wait_for(s.ctl, std::chrono::seconds(15)));
  CHECK(left_behind_since(before).empty());  // nothing new in /dev/shm over UDP
}

namespace {

// Real time, two spheres: kill -9 of sphere_exec 1; sphere 2's sys.fAlive and the plant's valve
// watchdog must see it within 500 ms, and a restarted executive rejoins. Over UDP on 127.0.0.1,
// as sphere_hil --restart-exec flies (see the lockstep kill test). With `security_set`, every
// process and the test's watcher (identity "monitor") run under DDS Security.
//
// Returns false, before any check of the executives, when the test's own watcher could not see
// the flight (secured and not last_try: none of its participants kept a status writer matched —
// CI, about 1 run in 5, with the executives flying and their logs clean), or when the plant never
// heard sphere 1's heartbeat before the kill (its log says when it does; CI, 2026-12-25: that one
// secure link stalled while the rest flew, so no lapse could be seen): the session failed, not
// what it observes. The caller then flies the whole session once more.
const std::string kKillTransport = "udp";

bool realtime_kill_and_rejoin(const std::string& name, int domain, bool secure, bool last_try = true) {
  Session s;
  s.dir = scratch(name);
  std::string set;
  std::vector<std::string> secure_args;
  if (secure) {
    set = s.dir + "/set";
    REQUIRE(run({SPHERE_SECURITY_SCRIPT, set, "--quiet"}, s.dir + "/set.out", s.dir + "/set.err", std::chrono::seconds(60)) == 0);
    secure_args = {"--secure", "--security-dir", set};
  }
  const std::string table = kData + "/hil_rejoin.yaml";
  const std::string d = std::to_string(domain);
  // The test watches sphere 2's status (sys.fAlive) and sphere 1's, as sphere_ctl would. Its
  // participant exists before the session's nodes start, so that its handshakes (under DDS
  // Security) run while theirs do (see the secured start below).
  hil::ParticipantOptions po;
  po.domain_id = domain;
  po.name = "test_watch";
  po.transport = hil::Transport::udp;  // the session's wires (kKillTransport)
  if (secure) po.security = {set, "monitor"};
  struct Watch {
    hil::Participant participant;
    hil::Reader<hil::Stream::status> status2, status1;
    Clock::time_point made = Clock::now();
    explicit Watch(const hil::ParticipantOptions& o) : participant(o), status2(participant, 2), status1(participant, 1) {}
  };
  auto watch = std::make_unique<Watch>(po);
  int watchers = 1;
  // A watcher that matched neither status writer within 5 s gives way to a new participant: under
  // DDS Security its handshake can stall as the nodes' do (hilnode::kSecureJoinAttempt).
  auto renew_if_stalled = [&] {
    if (secure && watch->status2.matched() == 0 && watch->status1.matched() == 0 &&
        Clock::now() - watch->made > std::chrono::seconds(5)) {
      watch.reset();
      watch = std::make_unique<Watch>(po);
      ++watchers;
    }
  };
  // Secured, the flight starts only once the watcher has matched both executives' status writers:
  // sphere_ctl, whose "ready" the plant waits for before it gives the epoch, starts then. A
  // watcher whose handshakes overlapped the real-time flight matched no status writer in 20 s,
  // through 4 and 8 new participants (CI, -j2), while the session flew; before the flight the
  // executives wait idle and the handshakes go through.
  s.start(table, domain, true, 2, kKillTransport, set, !secure);
  if (secure) {
    // Matched for 2 s on end: longer than an executive's join attempt, after which one that has
    // not joined the plant starts over with a new participant (and new status writers).
    Clock::time_point both_since{};
    const double matched_s = seconds_until(
        [&] {
          renew_if_stalled();
          if (watch->status2.matched() == 0 || watch->status1.matched() == 0) {
            both_since = {};
            return false;
          }
          if (both_since == Clock::time_point{}) both_since = Clock::now();
          return Clock::now() - both_since >= std::chrono::seconds(2);
        },
        std::chrono::seconds(15));
    INFO("watcher participants " << watchers << "; matched after " << matched_s << " s");
    INFO(read_file(s.dir + "/plant.err") << read_file(s.dir + "/e1.err") << read_file(s.dir + "/e2.err"));
    REQUIRE(matched_s >= 0);
    s.start_ctl();
  }
  std::uint8_t alive2 = 0;
  int phase1 = -1;
  auto poll = [&] {
    hil::wire::Status st;
    while (watch->status2.take_one(st)) alive2 = st.alive_mask();
    while (watch->status1.take_one(st)) phase1 = st.phase();
  };
  // Sphere 2 hears sphere 1's heartbeat once both fly.
  const double alive_s = seconds_until(
      [&] {
        poll();
        renew_if_stalled();
        return (alive2 & 0x2) != 0;
      },
      std::chrono::seconds(20));
  INFO("watcher participants " << watchers << "; the last matched status writers: sphere 2 " << watch->status2.matched()
                               << ", sphere 1 " << watch->status1.matched());
  INFO(read_file(s.dir + "/plant.err") << read_file(s.dir + "/e1.err") << read_file(s.dir + "/e2.err")
                                       << read_file(s.dir + "/ctl.err"));
  // A stalled session ends here: exactly its processes stopped, /dev/shm cleaned, to be flown again.
  auto stop_session = [&] {
    for (Proc* p : s.all) kill_and_reap(*p);
    watch.reset();
    hilnode::clean_stale_shm("/dev/shm", 0.0);
  };
  if (alive_s < 0 && !last_try && watch->status2.matched() == 0) {
    WARN("the watcher saw no status (" << watchers << " participants): flying the session again");
    stop_session();
    return false;
  }
  REQUIRE(alive_s >= 0);
  // The plant's watchdog must hear sphere 1's heartbeat before the kill can show it anything.
  // Under DDS Security that one link's handshake has stalled while the rest of the session flew
  // (the plant then never logged a lapse): a stalled session, flown again, as above.
  const double heard_s =
      seconds_until([&] { return contains(s.dir + "/plant.err", "sphere 1's heartbeat heard"); }, std::chrono::seconds(3));
  if (heard_s < 0 && !last_try) {
    WARN("the plant never heard sphere 1's heartbeat: flying the session again");
    stop_session();
    return false;
  }
  REQUIRE(heard_s >= 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // in the test (begins at 1.5 s)
  kill(s.exec1.pid, SIGKILL);
  // Both clocks run from the kill: sphere 2's sys.fAlive, and the plant's valve watchdog.
  const auto killed = Clock::now();
  double dead_s = -1, valves_s = -1;
  while (Clock::now() - killed < std::chrono::seconds(5) && (dead_s < 0 || valves_s < 0)) {
    poll();
    const double t = std::chrono::duration<double>(Clock::now() - killed).count();
    if (dead_s < 0 && (alive2 & 0x2) == 0) dead_s = t;
    if (valves_s < 0 && contains(s.dir + "/plant.err", "sphere 1's heartbeat lapsed")) valves_s = t;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  INFO("sphere 2 saw sphere 1 dead after " << dead_s << " s; the plant closed its valves after " << valves_s << " s");
  INFO(read_file(s.dir + "/plant.err"));
  CHECK(dead_s >= 0);
  CHECK(dead_s <= 0.5);
  CHECK(valves_s >= 0);
  CHECK(valves_s <= 0.5);
  REQUIRE(wait_for(s.exec1, std::chrono::seconds(5)));
  // Restarted: back within a second (the plant gives it the epoch), powered off until the
  // ground's power on at 6 s, which it takes.
  std::vector<std::string> restart = {kExec, table, "--sphere", "1", "--domain", d, "--realtime", "--transport", kKillTransport};
  restart.insert(restart.end(), secure_args.begin(), secure_args.end());
  s.exec1 = spawn(restart, s.dir + "/e1b.out", s.dir + "/e1b.err");
  const double back_s =
      seconds_until([&] { return contains(s.dir + "/plant.err", "sphere 1 is back"); }, std::chrono::seconds(10));
  INFO("rejoined after " << back_s << " s");
  WARN((secure ? "secure: " : "") << "seen dead after " << dead_s << " s, valves closed after " << valves_s
                                  << " s, rejoined after " << back_s << " s");
  CHECK(back_s >= 0);
  // Under DDS Security the restarted executive must also authenticate with each peer: usually
  // within 0.15–0.35 s here, but a lost handshake message costs Fast DDS 2.9's 0.5 s resend and a
  // lost crypto token a reliability round (seen: 0.86, 1.23, 1.30, 1.39 s in 20 runs), and after
  // 1.5 s unjoined sphere_exec starts over with a new participant (apps/sphere_exec/main.cpp).
  CHECK(back_s <= (secure ? 3.0 : 1.0));
  CHECK(seconds_until([&] { poll(); return (alive2 & 0x2) != 0; }, std::chrono::seconds(2)) >= 0);
  CHECK(seconds_until([&] { poll(); return phase1 == 0; }, std::chrono::seconds(2)) >= 0);  // powered off
  CHECK(seconds_until([&] { poll(); return phase1 > 0; }, std::chrono::seconds(8)) >= 0);   // power on at 6 s
  // The run ends at its duration limit; sphere 1 lost its test: exit 1, every process ends.
  REQUIRE(wait_for(s.plant, std::chrono::seconds(20)));
  CHECK(s.plant.status == 1);
  CHECK(wait_for(s.exec1, std::chrono::seconds(15)));
  CHECK(wait_for(s.exec2, std::chrono::seconds(15)));
  CHECK(wait_for(s.ctl, std::chrono::seconds(15)));
  watch.reset();  // its shared-memory ports too: then nothing of the session's is in use
  hilnode::clean_stale_shm("/dev/shm", 0.0);  // what the killed executive left
  return true;
}

}  // namespace

TEST_CASE("real time: a killed sphere_exec is seen dead within 500 ms, its valves closed, and it rejoins",
          "[hil][process][faults]") {
  realtime_kill_and_rejoin("realtime_kill", 111, false);
}

TEST_CASE("secure sessions, real time: a killed sphere_exec is seen dead within 500 ms and rejoins under DDS Security",
          "[hil][process][faults][security]") {
  if (!realtime_kill_and_rejoin("realtime_kill_secure", 147, true, false))
    realtime_kill_and_rejoin("realtime_kill_secure_again", 147, true);
}

TEST_CASE("real time: kill -9 of sphere_plant makes every executive close its valves, say so and exit 1",
          "[hil][process][faults]") {
  Session s;
  s.dir = scratch("plant_kill");
  s.start(kData + "/hil_rejoin.yaml", 112, true, 2);
  REQUIRE(seconds_until([&] { return fs::exists(s.dir + "/out/sphere1_test1_1.csv"); }, std::chrono::seconds(30)) >= 0);
  kill(s.plant.pid, SIGKILL);
  REQUIRE(wait_for(s.plant, std::chrono::seconds(5)));
  const auto t0 = Clock::now();
  REQUIRE(wait_for(s.exec1, std::chrono::seconds(10)));
  REQUIRE(wait_for(s.exec2, std::chrono::seconds(10)));
  const double exit_s = std::chrono::duration<double>(Clock::now() - t0).count();
  INFO(read_file(s.dir + "/e1.err") + read_file(s.dir + "/e2.err"));
  CHECK(s.exec1.status == 1);
  CHECK(s.exec2.status == 1);
  // The lease (300 ms) and the teardown; a plant killed while it pushed to an executive's
  // shared-memory port leaves that port's lock held, and the executive's teardown then waits out
  // Fast DDS's 1 s lock timeout before it ends with exit 1 (hilnode::exit_on_teardown_failure).
  CHECK(exit_s < 3.0);
  CHECK(contains(s.dir + "/e1.err", "valves closed"));
  CHECK(contains(s.dir + "/e2.err", "valves closed"));
  CHECK(wait_for(s.ctl, std::chrono::seconds(10)));
  CHECK(s.ctl.status == 1);
  hilnode::clean_stale_shm("/dev/shm", 0.0);
}

TEST_CASE("the sphere_ctl panel powers on the sphere it names, and shows each sphere's status line",
          "[hil][process][panel]") {
  Session s;
  s.dir = scratch("panel");
  const std::string table = kData + "/hil_rejoin.yaml";
  hilnode::clean_stale_shm("/dev/shm", 0.0);
  s.plant = spawn({kPlant, table, "--out", s.dir + "/out", "--domain", "114", "--realtime"}, s.dir + "/plant.out",
                  s.dir + "/plant.err");
  s.exec1 = spawn({kExec, table, "--sphere", "1", "--domain", "114", "--realtime"}, s.dir + "/e1.out", s.dir + "/e1.err");
  s.exec2 = spawn({kExec, table, "--sphere", "2", "--domain", "114", "--realtime"}, s.dir + "/e2.out", s.dir + "/e2.err");
  std::ofstream(s.dir + "/commands.txt") << "on 1\nbogus\nbegin\n";
  s.ctl = spawn({kCtl, "--domain", "114"}, s.dir + "/ctl.out", s.dir + "/ctl.err", s.dir + "/commands.txt");
  s.all = {&s.plant, &s.exec1, &s.exec2, &s.ctl};
  hil::ParticipantOptions po;
  po.domain_id = 114;
  po.name = "test_watch";
  hil::Participant watch(po);
  hil::Reader<hil::Stream::status> status1(watch, 1), status2(watch, 2);
  int phase1 = -1, phase2 = -1;
  const double on_s = seconds_until(
      [&] {
        hil::wire::Status st;
        while (status1.take_one(st)) phase1 = st.phase();
        while (status2.take_one(st)) phase2 = st.phase();
        return phase1 > 0;
      },
      std::chrono::seconds(20));
  INFO(read_file(s.dir + "/ctl.out") + read_file(s.dir + "/ctl.err") + read_file(s.dir + "/plant.err"));
  CHECK(on_s >= 0);
  CHECK(phase1 == static_cast<int>(exec::Phase::Idle));
  CHECK(phase2 == static_cast<int>(exec::Phase::Off));  // only sphere 1 was named
  REQUIRE(wait_for(s.ctl, std::chrono::seconds(30)));  // it keeps watching until the run (8 s) ends
  CHECK(s.ctl.status == 0);
  CHECK(contains(s.dir + "/ctl.out", "sent: on 1"));
  CHECK(contains(s.dir + "/ctl.err", "unknown command 'bogus'"));
  CHECK(contains(s.dir + "/ctl.err", "begin needs a test number"));
  REQUIRE(wait_for(s.plant, std::chrono::seconds(20)));  // the table's 8 s duration limit
  CHECK(wait_for(s.exec1, std::chrono::seconds(15)));
  CHECK(wait_for(s.exec2, std::chrono::seconds(15)));
}
