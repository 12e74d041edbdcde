// Fault campaigns over the HIL (sphere_sim campaign --hil): every run is `sphere_hil run
// --realtime` on a DDS domain of its own, and the fault exec_restart kills one sphere_exec with
// SIGKILL and starts it again. The plant must see the executive's heartbeat lapse (and close its
// valves) within 500 ms of the kill and see it back; the results table says when; the campaign
// leaves no process of its own and nothing in /dev/shm behind.
#include <dirent.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "../hil/hil_fixtures.hpp"
#include "../support/csv.hpp"
#include "process.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres::test;

namespace {

const std::string kData = SPHERES_TEST_DATA_DIR;
constexpr auto kTimeout = std::chrono::milliseconds(120000);

std::string scratch(const std::string& name) { return ::spheres::test::scratch_dir("spheres_hil_campaign", name); }

// Processes whose command line mentions `text` (the test's own scratch folder: only its runs do).
int processes_mentioning(const std::string& text) {
  int n = 0;
  if (DIR* d = opendir("/proc")) {
    while (dirent* e = readdir(d)) {
      const std::string pid = e->d_name;
      if (pid.find_first_not_of("0123456789") != std::string::npos || std::stoi(pid) == getpid()) continue;
      std::ifstream f("/proc/" + pid + "/cmdline");
      std::string cmd((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      if (cmd.find(text) != std::string::npos) ++n;
    }
    closedir(d);
  }
  return n;
}

}  // namespace

TEST_CASE("campaign --hil: an executive killed and restarted is seen gone within 500 ms and back, in the table",
          "[hil][process][campaign]") {
  const std::string dir = scratch("restart");
  const std::string faults = dir + "/faults.yaml";
  std::ofstream(faults) << "format: spheres-faults/1\n"
                           "faults:\n"
                           "  - name: nominal\n"
                           "  - name: sphere 1 executive restarted\n"
                           "    sphere: 1\n"
                           "    fault: {type: exec_restart, at: 3.0, down: 0.5}\n";
  const auto before = fastdds_shm_files();
  // hil_rejoin.yaml: two spheres, 8 s, a second power on at 6 s for the one that rejoined.
  const int rc = run({SPHERE_SIM_EXE, "campaign", kData + "/hil_rejoin.yaml", "--faults", faults, "--runs", "1", "--hil",
                      "--domain-base", "148", "--out", dir + "/results"},
                     dir + "/campaign.out", dir + "/campaign.err", kTimeout);
  INFO(read_file(dir + "/campaign.err") << read_file(dir + "/campaign.out"));
  REQUIRE(rc == 0);
  const auto rows = read_csv(dir + "/results/results.csv");
  REQUIRE(rows.size() == 3);
  const std::vector<std::string>& header = rows[0];
  auto col = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    REQUIRE(it != header.end());
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t fault = col("fault"), lapsed = col("exec_lapsed_at_s"), back = col("exec_back_at_s"), secs = col("sim_seconds");
  REQUIRE(rows[1][fault] == "nominal");
  REQUIRE(rows[1][lapsed].empty());  // nobody's heartbeat lapsed
  REQUIRE(rows[2][fault] == "sphere 1 executive restarted");
  REQUIRE(!rows[2][lapsed].empty());
  REQUIRE(!rows[2][back].empty());
  const double lapsed_s = std::stod(rows[2][lapsed]), back_s = std::stod(rows[2][back]);
  // The kill comes 3 s after sphere_hil started the processes; the plant's clock starts once they
  // have joined, so in plant time the kill is at most 3 s in, and the lapse at most 0.5 s later.
  CHECK(lapsed_s > 1.0);
  CHECK(lapsed_s < 3.5);
  // Restarted 0.5 s after the kill, it rejoins (a new participant matched, ready, granted).
  CHECK(back_s > lapsed_s);
  CHECK(back_s - lapsed_s < 3.0);
  CHECK(std::stod(rows[2][secs]) == Approx(8.0).margin(0.01));  // the run went on to its end
  // Nothing of the campaign runs on, and the killed executive's Fast DDS files are gone.
  CHECK(processes_mentioning(dir) == 0);
  CHECK(left_behind_since(before).empty());
}

TEST_CASE("campaign: exec_restart without --hil, or sphere_hil --restart-exec in lockstep, is refused with exit 2",
          "[hil][process][campaign]") {
  const std::string dir = scratch("refused");
  const std::string faults = dir + "/faults.yaml";
  std::ofstream(faults) << "format: spheres-faults/1\n"
                           "faults:\n"
                           "  - name: restart\n"
                           "    sphere: 1\n"
                           "    fault: {type: exec_restart, at: 3.0}\n";
  REQUIRE(run({SPHERE_SIM_EXE, "campaign", kData + "/hil_rejoin.yaml", "--faults", faults, "--runs", "1", "--out",
               dir + "/results"},
              dir + "/1.out", dir + "/1.err", kTimeout) == 2);
  CHECK_THAT(read_file(dir + "/1.err"), Catch::Contains("exec_restart kills a sphere_exec: it needs --hil"));
  REQUIRE(run({SPHERE_HIL_EXE, "run", kData + "/hil_rejoin.yaml", "--restart-exec", "1@2", "--domain", "148", "--out",
               dir + "/hil"},
              dir + "/2.out", dir + "/2.err", kTimeout) == 2);
  CHECK_THAT(read_file(dir + "/2.err"), Catch::Contains("--restart-exec: needs --realtime"));
  REQUIRE(run({SPHERE_HIL_EXE, "run", kData + "/hil_rejoin.yaml", "--realtime", "--restart-exec", "4@2", "--out", dir + "/hil"},
              dir + "/3.out", dir + "/3.err", kTimeout) == 2);
  CHECK_THAT(read_file(dir + "/3.err"), Catch::Contains("is not N@T[+D]"));
  REQUIRE(run({SPHERE_HIL_EXE, "run", kData + "/hil_rejoin.yaml", "--realtime", "--restart-exec", "3@2", "--out", dir + "/hil"},
              dir + "/4.out", dir + "/4.err", kTimeout) == 2);
  CHECK_THAT(read_file(dir + "/4.err"), Catch::Contains("the table has no sphere 3"));
}
