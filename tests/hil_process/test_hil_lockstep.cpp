// The HIL substitute in lockstep, as processes: sphere_hil run starts
// sphere_plant, one sphere_exec per sphere and sphere_ctl --script; their telemetry must be byte
// for byte what sphere_sim run writes for the same table and seed, over shared memory and over
// UDP, two sessions on different domains must not hear each other, and every child must be gone
// after a clean run or a SIGTERM, with nothing left in /dev/shm. Run serially (CMake): the /dev/shm
// census and the process census must not see another test's processes.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "../hil/hil_fixtures.hpp"
#include "process.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres::test;

namespace {

const std::string kConfig = SPHERES_SOURCE_CONFIG_DIR;
const std::string kSim = SPHERE_SIM_EXE;
const std::string kHil = SPHERE_HIL_EXE;
constexpr auto kRunTimeout = std::chrono::milliseconds(180000);

std::string scratch(const std::string& name) { return ::spheres::test::scratch_dir("spheres_hil_test", name); }

std::set<std::string> csvs(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".csv") out.insert(e.path().filename().string());
  return out;
}

/// sphere_sim run and sphere_hil run of `table`: the same CSV files, byte for byte.
void check_identical(const std::string& table, int domain, const std::string& transport,
                     const std::vector<std::string>& extra = {}) {
  const std::string base = scratch(fs::path(table).stem().string() + "_" + transport);
  const std::string sim = base + "/sim", hil = base + "/hil";
  const std::string path = kConfig + "/tests/" + table;
  REQUIRE(run({kSim, "run", path, "--out", sim, "--quiet"}, base + "/sim.out", base + "/sim.err", kRunTimeout) == 0);
  std::vector<std::string> argv = {kHil, "run", path, "--out", hil, "--quiet", "--domain", std::to_string(domain),
                                   "--transport", transport};
  argv.insert(argv.end(), extra.begin(), extra.end());
  const int rc = run(argv, base + "/hil.out", base + "/hil.err", kRunTimeout);
  INFO(read_file(base + "/hil.err"));
  REQUIRE(rc == 0);
  const auto a = csvs(sim), b = csvs(hil);
  REQUIRE(!a.empty());
  CHECK(a == b);
  for (const auto& f : a) {
    INFO(f);
    const std::string x = read_file(sim + "/" + f), y = read_file(hil + "/" + f);
    CHECK(x.size() > 1000);
    CHECK(x == y);
  }
  const std::string summary = read_file(hil + "/summary.json");
  CHECK(summary.find("\"scheduler\": \"hil-lockstep\"") != std::string::npos);
  CHECK(summary.find("\"exit_code\": 0") != std::string::npos);
  // No valve command had to be revised: the schedules sent ahead held (exec_link.hpp).
  CHECK(read_file(base + "/hil.err").find("revised") == std::string::npos);
}

}  // namespace

TEST_CASE("sphere_hil run over shared memory writes telemetry byte-identical to sphere_sim run", "[hil][process]") {
  const auto before = fastdds_shm_files();
  SECTION("example 1, one sphere") { check_identical("example1_waypoints.yaml", 101, "shm"); }
  SECTION("example 2, two spheres in formation") { check_identical("example2_formation.yaml", 102, "shm"); }
  SECTION("example 3, three spheres") { check_identical("example3_triangle.yaml", 103, "shm"); }
  // A clean run leaves nothing in /dev/shm (every DDS entity deleted in order).
  CHECK(left_behind_since(before).empty());
}

TEST_CASE("sphere_hil run over UDP on 127.0.0.1 writes the same telemetry", "[hil][process]") {
  check_identical("example3_triangle.yaml", 104, "udp");
}

TEST_CASE("secure sessions: under DDS Security sphere_hil run writes the same telemetry", "[hil][process][security]") {
  // Authentication, access control and AES-GCM on every wire change no byte.
  const auto before = fastdds_shm_files();
  SECTION("example 3 with a set made by sphere_security") {
    const std::string set = scratch("security_set") + "/set";
    REQUIRE(run({SPHERE_SECURITY_SCRIPT, set, "--quiet"}, set + ".out", set + ".err", kRunTimeout) == 0);
    check_identical("example3_triangle.yaml", 142, "shm", {"--secure", "--security-dir", set});
  }
  SECTION("example 2 over UDP with a fresh set sphere_hil makes for the session") {
    auto session_sets = [] {
      std::set<std::string> out;
      for (const auto& e : fs::directory_iterator(fs::temp_directory_path()))
        if (e.path().filename().string().rfind("spheres_security_", 0) == 0) out.insert(e.path().string());
      return out;
    };
    const auto sets_before = session_sets();
    check_identical("example2_formation.yaml", 146, "udp", {"--secure"});
    CHECK(session_sets() == sets_before);  // the session's keys went with it
  }
  CHECK(left_behind_since(before).empty());
}

TEST_CASE("a thruster stuck open over the HIL: the executive names it as in process, summary.json says so", "[hil][process]") {
  // The detector runs in sphere_exec; its finding travels in the Summary sample
  // to the plant's summary.json, and the flight (fault, detection, abort) stays byte-identical.
  const std::string base = scratch("stuck_thruster");
  std::string table = read_file(kConfig + "/tests/example1_waypoints.yaml");
  const std::string anchor = "    pads_master: true";
  const auto at = table.find(anchor);
  REQUIRE(at != std::string::npos);
  table.insert(table.find('\n', at) + 1, "    faults: [{type: stuck_open, thruster: 3, at: 20.0}]\n");
  const std::string path = base + "/stuck_open.yaml";
  { std::ofstream(path) << table; }
  REQUIRE(run({kSim, "run", path, "--out", base + "/sim", "--quiet"}, base + "/sim.out", base + "/sim.err", kRunTimeout) == 1);
  const int rc = run({kHil, "run", path, "--out", base + "/hil", "--quiet", "--domain", "138"}, base + "/hil.out",
                     base + "/hil.err", kRunTimeout);
  INFO(read_file(base + "/hil.err"));
  CHECK(rc == 1);  // the test was aborted: not finished, as in process
  const auto sim = nlohmann::json::parse(read_file(base + "/sim/summary.json"));
  const auto hil = nlohmann::json::parse(read_file(base + "/hil/summary.json"));
  const auto& fs = sim["spheres"][0]["thruster_fault"];
  const auto& fh = hil["spheres"][0]["thruster_fault"];
  REQUIRE(fs.is_object());
  CHECK(fs["thruster"] == 3);
  CHECK(fs["kind"] == "stuck open");
  CHECK(fs["detected_at_s"].get<double>() > 20.0);
  CHECK(fs["detected_at_s"].get<double>() < 21.0);
  CHECK(fh == fs);
  CHECK(hil["spheres"][0]["fault_residual_peak"] == sim["spheres"][0]["fault_residual_peak"]);
  CHECK(read_file(base + "/hil/sphere1_test1_1.csv") == read_file(base + "/sim/sphere1_test1_1.csv"));
}

TEST_CASE("two HIL sessions on different domains fly at the same time without crosstalk", "[hil][process]") {
  const std::string base = scratch("two_domains");
  const std::string t1 = kConfig + "/tests/example1_waypoints.yaml", t3 = kConfig + "/tests/example3_triangle.yaml";
  REQUIRE(run({kSim, "run", t1, "--out", base + "/sim1", "--quiet"}, base + "/s1.out", base + "/s1.err", kRunTimeout) == 0);
  REQUIRE(run({kSim, "run", t3, "--out", base + "/sim3", "--quiet"}, base + "/s3.out", base + "/s3.err", kRunTimeout) == 0);
  Proc a = spawn({kHil, "run", t1, "--out", base + "/hil1", "--quiet", "--domain", "105"}, base + "/a.out", base + "/a.err");
  Proc b = spawn({kHil, "run", t3, "--out", base + "/hil3", "--quiet", "--domain", "106"}, base + "/b.out", base + "/b.err");
  const bool a_done = wait_for(a, kRunTimeout), b_done = wait_for(b, kRunTimeout);
  kill_and_reap(a);
  kill_and_reap(b);
  INFO(read_file(base + "/a.err") + read_file(base + "/b.err"));
  REQUIRE(a_done);
  REQUIRE(b_done);
  CHECK(a.status == 0);
  CHECK(b.status == 0);
  // Each session's sphere 1 flew its own table: both files equal their in-process runs.
  CHECK(read_file(base + "/hil1/sphere1_test1_1.csv") == read_file(base + "/sim1/sphere1_test1_1.csv"));
  for (int s = 1; s <= 3; ++s) {
    const std::string f = "/sphere" + std::to_string(s) + "_test1_1.csv";
    CHECK(read_file(base + "/hil3" + f) == read_file(base + "/sim3" + f));
  }
  CHECK(!fs::exists(base + "/hil1/sphere2_test1_1.csv"));
}

TEST_CASE("SIGTERM to sphere_hil stops every child it started, by PID, and leaves no orphan", "[hil][process]") {
  const std::string base = scratch("sigterm");
  const auto before = fastdds_shm_files();
  Proc p = spawn({kHil, "run", kConfig + "/tests/example2_formation.yaml", "--out", base + "/out", "--domain", "107"},
                 base + "/out.txt", base + "/err.txt");
  // Wait until the four children are up and the run is under way.
  std::vector<pid_t> pids;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (pids.size() < 4 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    pids = started_pids(read_file(base + "/err.txt"));
  }
  REQUIRE(pids.size() == 4);  // plant, two executives, ground
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  for (pid_t c : pids) CHECK(pid_alive(c));
  kill(p.pid, SIGTERM);
  const bool ended = wait_for(p, std::chrono::milliseconds(30000));
  kill_and_reap(p);
  INFO(read_file(base + "/err.txt"));
  REQUIRE(ended);
  CHECK(p.status == 128 + SIGTERM);
  for (pid_t c : pids) CHECK_FALSE(pid_alive(c));
  CHECK(left_behind_since(before).empty());
}

TEST_CASE("a lockstep node with nothing to do waits as long as the plant flies on: only a plant that stands still is hung",
          "[hil][process]") {
  // The scripted ground of example 2 has nothing to send after its start commands, so the plant
  // grants it nothing for the whole flight (about 10 s of wall time here, over 30 s under ASan).
  // Its wait used to count as "no grant: plant gone?" after a fixed 30 s; it now counts only while
  // the plant's own time (carried by its heartbeat) stands still. With a 1 s timeout the flight
  // must still end normally.
  const std::string base = scratch("idle_ground");
  const int rc = run({kHil, "run", kConfig + "/tests/example2_formation.yaml", "--out", base + "/out", "--quiet",
                      "--domain", "131", "--node-timeout", "1"},
                     base + "/o.txt", base + "/e.txt", kRunTimeout);
  INFO(read_file(base + "/e.txt"));
  REQUIRE(rc == 0);
  const nlohmann::json j = nlohmann::json::parse(read_file(base + "/out/summary.json"));
  REQUIRE(j["run"]["wall_seconds"].get<double>() > 2.0);  // the ground did wait several timeouts
  REQUIRE(j["run"]["exit_code"].get<int>() == 0);
  REQUIRE(j["spheres"][1]["tests_completed"].get<int>() == 1);
}

TEST_CASE("sphere_hil run refuses a bad table before it starts any process", "[hil][process]") {
  const std::string base = scratch("bad");
  std::ofstream(base + "/bad.yaml") << "spheres: [ {id: 1, tests: nope} ]\n";
  const int rc = run({kHil, "run", base + "/bad.yaml", "--out", base + "/out", "--domain", "108"}, base + "/o.txt",
                     base + "/e.txt", std::chrono::milliseconds(30000));
  CHECK(rc == 2);
  const std::string err = read_file(base + "/e.txt");
  CHECK(err.find("bad.yaml") != std::string::npos);
  CHECK(started_pids(err).empty());
}

TEST_CASE("sphere_hil run --realtime flies example 1 to its end on the plant's clock", "[hil][process][realtime]") {
  const std::string base = scratch("realtime");
  const int rc = run({kHil, "run", kConfig + "/tests/example1_waypoints.yaml", "--out", base + "/out", "--quiet",
                      "--realtime", "--domain", "109"},
                     base + "/o.txt", base + "/e.txt", kRunTimeout);
  INFO(read_file(base + "/e.txt"));
  REQUIRE(rc == 0);
  const std::string summary = read_file(base + "/out/summary.json");
  CHECK(summary.find("\"scheduler\": \"hil-realtime\"") != std::string::npos);
  CHECK(summary.find("\"completed\": true") != std::string::npos);
  // The latency figures exist (their values are figures for the note, not assertions).
  CHECK(summary.find("\"event_latency_us\"") != std::string::npos);
  CHECK(summary.find("\"valve_latency_us\"") != std::string::npos);
  CHECK(read_file(base + "/out/sphere1_test1_1.csv").size() > 1000);
}
