// `sphere_sim run` and `validate` when things go wrong: a full disk,
// an output folder that cannot be used or is already used, a planted symlink, impossible run
// limits. Each ends with one escaped `error:` line, exit code 2, flushed files and, once a run
// has started, a summary.json that says what happened. As a user sees it: the real program.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "../support/run_command.hpp"
#include "../support/temp_file.hpp"

namespace fs = std::filesystem;

namespace {

std::string data(const std::string& f) { return std::string(SPHERES_TEST_DATA_DIR) + "/" + f; }
std::string example(const std::string& f) { return std::string(SPHERES_SOURCE_CONFIG_DIR) + "/tests/" + f; }

spheres::test::CommandResult sim(const std::string& args) {
  return spheres::test::run_command(std::string(SPHERE_SIM_EXE) + " " + args);
}

// A private scratch folder per test case, removed at the end.
struct Scratch {
  explicit Scratch(const std::string& name)
      : path(fs::temp_directory_path() / ("spheres-fail-" + std::to_string(::getpid()) + "-" + name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path path;
};

nlohmann::json summary(const fs::path& dir) { return nlohmann::json::parse(std::ifstream(dir / "summary.json")); }

// Lines of the output that start with `prefix`.
int lines_starting(const std::string& out, const std::string& prefix) {
  int n = 0;
  std::size_t at = 0;
  while (at < out.size()) {
    const std::size_t end = out.find('\n', at);
    if (out.compare(at, prefix.size(), prefix) == 0) ++n;
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return n;
}

}  // namespace

TEST_CASE("a full disk stops the run with the file named, exit 2, whole rows and a summary that says so", "[apps][run][failures]") {
  // The file-size limit stands in for a full disk (each write past it fails with EFBIG; SIGXFSZ is
  // ignored as a shell does). It used to exit 0 with the CSVs cut mid-row.
  Scratch s("disk");
  const fs::path out = s.path / "run";
  const auto r = spheres::test::run_command("bash -c 'trap \"\" XFSZ; ulimit -f 100; exec " + std::string(SPHERE_SIM_EXE) +
                                            " run " + example("example2_formation.yaml") + " --quiet --out " + out.string() + "'");
  INFO(r.out);
  REQUIRE(r.exit_code == 2);
  REQUIRE(lines_starting(r.out, "error: ") == 1);
  REQUIRE_THAT(r.out, Catch::Contains("error: cannot write telemetry file " + out.string() + "/sphere") &&
                          Catch::Contains("File too large"));
  const nlohmann::json j = summary(out);
  REQUIRE(j["run"]["exit_code"] == 2);
  REQUIRE(j["run"]["completed"] == false);
  REQUIRE_THAT(j["run"]["error"].get<std::string>(), Catch::Contains("File too large"));
  // Every file that was written holds whole rows: the half-written one was cut back.
  for (const auto& f : j["telemetry_files"]) {
    const std::string text = spheres::test::read_text(f.get<std::string>());
    INFO(f);
    REQUIRE(!text.empty());
    REQUIRE(text.back() == '\n');
    const auto fields = [](const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; };
    std::istringstream lines(text);
    std::string header, row;
    std::getline(lines, header);
    while (std::getline(lines, row)) REQUIRE(fields(row) == fields(header));
  }
}

TEST_CASE("an output folder that cannot be made is refused before anything flies", "[apps][run][failures]") {
  Scratch s("bad_out");
  std::ofstream(s.path / "a_file") << "x";
  const std::string too_long = (s.path / std::string(300, 'n')).string();
  for (const auto& [out, why] : std::vector<std::pair<std::string, std::string>>{
           {"/proc/spheres_no_such_folder", "cannot create the folder"},
           {(s.path / "a_file").string(), "cannot create the folder"},
           {too_long, "File name too long"}}) {
    INFO(out);
    const auto r = sim("run " + data("exec_hold.yaml") + " --quiet --out " + out);
    INFO(r.out);
    REQUIRE(r.exit_code == 2);
    REQUIRE(lines_starting(r.out, "error: --out " + out + ": ") == 1);
    REQUIRE_THAT(r.out, Catch::Contains(why));
    REQUIRE_THAT(r.out, !Catch::Contains("simulated in"));  // nothing flew
  }
}

TEST_CASE("a non-empty --out is refused without --force, and --force removes only an earlier run's files", "[apps][run][failures]") {
  Scratch s("reuse");
  const fs::path out = s.path / "run";
  REQUIRE(sim("run " + data("exec_hold.yaml") + " --quiet --out " + out.string()).exit_code == 0);
  std::ofstream(out / "notes.txt") << "mine";
  std::ofstream(out / "sphere1_test9_1.csv") << "stale";  // an earlier run's file, as its name says
  const auto refused = sim("run " + data("exec_hold.yaml") + " --quiet --out " + out.string());
  INFO(refused.out);
  REQUIRE(refused.exit_code == 2);
  REQUIRE_THAT(refused.out, Catch::Contains("the folder is not empty (4 entries)") && Catch::Contains("--force"));
  REQUIRE(sim("run " + data("exec_hold.yaml") + " --quiet --force --out " + out.string()).exit_code == 0);
  REQUIRE(fs::exists(out / "notes.txt"));               // not ours: kept
  REQUIRE_FALSE(fs::exists(out / "sphere1_test9_1.csv"));  // ours, stale: gone
  REQUIRE(summary(out)["telemetry_files"].size() == 1);
}

TEST_CASE("a planted symlink is never written through", "[apps][run][failures]") {
  // Telemetry used to follow a symlink named like its file and overwrite the link's target.
  Scratch s("symlink");
  const fs::path out = s.path / "run", target = s.path / "precious.txt";
  std::ofstream(target) << "keep me";
  fs::create_directories(out);
  fs::create_symlink(target, out / "sphere1_test1_1.csv");
  const auto r = sim("run " + data("exec_hold.yaml") + " --quiet --force --out " + out.string());
  INFO(r.out);
  REQUIRE(r.exit_code == 2);
  REQUIRE_THAT(r.out, Catch::Contains("cannot create " + out.string() + "/sphere1_test1_1.csv: it already exists"));
  REQUIRE(spheres::test::read_text(target.string()) == "keep me");
  REQUIRE(summary(out)["run"]["exit_code"] == 2);
}

TEST_CASE("run --telemetry-rate decimates the rows, and a run whose telemetry could grow past 1 GB is warned about", "[apps][run][failures]") {
  Scratch s("rate");
  REQUIRE(sim("run " + data("exec_hold.yaml") + " --quiet --out " + (s.path / "full").string()).exit_code == 0);
  REQUIRE(sim("run " + data("exec_hold.yaml") + " --quiet --telemetry-rate 1 --out " + (s.path / "one_hz").string()).exit_code == 0);
  auto rows = [](const fs::path& f) {
    const std::string t = spheres::test::read_text(f.string());
    return static_cast<long>(std::count(t.begin(), t.end(), '\n')) - 1;
  };
  const long full = rows(s.path / "full" / "sphere1_test1_1.csv"), one = rows(s.path / "one_hz" / "sphere1_test1_1.csv");
  const double seconds = summary(s.path / "one_hz")["run"]["sim_seconds"].get<double>();
  INFO(full << " rows at the control rate, " << one << " at 1 Hz over " << seconds << " s");
  REQUIRE(full > 5 * one);
  REQUIRE(std::abs(static_cast<double>(one) - seconds) <= seconds * 0.2 + 2.0);  // about one a second of the test
  // The same table with a duration limit of 10^6 s: 1e6 s x 10 rows/s x the bytes of a row as this
  // run wrote them (the estimate rounds them up a little).
  const double row_bytes = static_cast<double>(fs::file_size(s.path / "full" / "sphere1_test1_1.csv")) / static_cast<double>(full);
  const double expected_gb = 1e6 * 10.0 * row_bytes / 1e9;
  const auto warned = sim("run " + data("exec_hold.yaml") + " --set simulation.duration_limit=1000000 --quiet --out " +
                          (s.path / "long").string());
  INFO(warned.out);
  REQUIRE(warned.exit_code == 0);  // it ends when its test does; the warning came before
  REQUIRE_THAT(warned.out, Catch::Contains("warning: the telemetry may grow to ") && Catch::Contains("--telemetry-rate"));
  const std::string said = warned.out.substr(warned.out.find("may grow to ") + 12);
  const double warned_gb = std::stod(said);
  INFO("warned of " << warned_gb << " GB; rows of " << row_bytes << " bytes make " << expected_gb << " GB");
  REQUIRE(said.compare(said.find_first_not_of("0123456789."), 3, " GB") == 0);
  REQUIRE(warned_gb >= expected_gb);
  REQUIRE(warned_gb <= 1.25 * expected_gb);
  const auto quiet = sim("run " + data("exec_hold.yaml") + " --set simulation.duration_limit=1000000 --quiet --telemetry-rate 0.1 --out " + (s.path / "long_decimated").string());
  REQUIRE_THAT(quiet.out, !Catch::Contains("warning: the telemetry"));
}

TEST_CASE("validate applies the run's own checks of the duration limit", "[apps][validate][failures]") {
  // These used to validate and then fail in run.
  for (const char* bad : {"abc", "-5", "0", ".nan", "2e6"}) {
    INFO(bad);
    const auto r = sim("validate " + data("exec_hold.yaml") + " --set simulation.duration_limit=" + bad);
    INFO(r.out);
    REQUIRE(r.exit_code == 2);
    // Located where the file has the key it overrides (line 7).
    REQUIRE(lines_starting(r.out, "error: " + data("exec_hold.yaml") + ":7:") == 1);
    REQUIRE_THAT(r.out, Catch::Contains("simulation.duration_limit"));
  }
}

TEST_CASE("a sphere that completed no test has no final error in summary.json: null, not 0", "[apps][run][failures]") {
  Scratch s("null");
  const auto r = sim("run " + data("exec_abort.yaml") + " --quiet --out " + s.path.string() + "/run");
  REQUIRE(r.exit_code == 1);
  const nlohmann::json sp = summary(s.path / "run")["spheres"][0];
  REQUIRE(sp["tests_completed"] == 0);
  REQUIRE(sp["final_position_error_m"].is_null());
  REQUIRE(sp["final_attitude_error_deg"].is_null());
  REQUIRE_THAT(r.out, Catch::Contains("final error none (no test ended)"));
}

TEST_CASE("an output folder the user may not write is refused with exit 2, not an abort", "[apps][run][failures]") {
  // `sphere_sim run example1 --out /usr` as an unprivileged user, or a read-only out folder,
  // aborted with exit 134. Here: a folder of mode 0555. Run as root (CI containers), the program
  // loses the capabilities that would let it write there anyway (util-linux's setpriv).
  Scratch s("read_only");
  const fs::path out = s.path / "read_only";
  fs::create_directories(out);
  fs::permissions(out, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read | fs::perms::group_exec |
                           fs::perms::others_read | fs::perms::others_exec);
  const std::string as_user = ::geteuid() == 0 ? "setpriv --bounding-set=-dac_override,-dac_read_search,-fowner " : "";
  const auto r = spheres::test::run_command(as_user + SPHERE_SIM_EXE + " run " + example("example1_waypoints.yaml") +
                                            " --quiet --out " + out.string());
  fs::permissions(out, fs::perms::owner_all);
  INFO(r.out);
  REQUIRE(r.exit_code == 2);
  REQUIRE(lines_starting(r.out, "error: --out " + out.string() + ": cannot write into the folder: Permission denied") == 1);
}

TEST_CASE("NaN on the command line is refused for every number option, exit 2", "[apps][failures]") {
  // CLI11's range checks compare, and NaN fails no comparison: `bench plant --seconds nan` flew
  // NaN seconds and `inspect vehicle --com nan 0 0` printed a NaN centre of mass.
  const std::vector<std::string> commands = {"bench plant --seconds nan", "inspect vehicle flight --com nan 0 0",
                                             "inspect vehicle flight --thrust NaN",
                                             "run " + data("exec_hold.yaml") + " --telemetry-rate nan", "bench pads --seconds -nan"};
  for (const std::string& args : commands) {
    INFO(args);
    const auto r = sim(args);
    INFO(r.out);
    REQUIRE(r.exit_code == 2);
    REQUIRE_THAT(r.out, Catch::Contains("not a finite number") || Catch::Contains("out of range"));
    REQUIRE_THAT(r.out, !Catch::Contains("simulated"));
  }
}

TEST_CASE("a tank that runs dry is reported: when, how much, and why the test did not finish", "[apps][run][failures]") {
  Scratch s("dry");
  const auto r = sim("run " + example("example2_formation.yaml") + " --set vehicle=" + data("vehicle_nearly_empty.yaml") +
                     " --quiet --out " + (s.path / "run").string());
  INFO(r.out);
  REQUIRE(r.exit_code == 1);
  const nlohmann::json j = summary(s.path / "run");
  for (const auto& sp : j["spheres"]) {
    REQUIRE(sp["tank_empty_at_s"].is_number());
    REQUIRE(sp["tank_empty_at_s"].get<double>() < j["run"]["sim_seconds"].get<double>());
    REQUIRE(sp["propellant_used_kg"].get<double>() == Approx(0.002).epsilon(1e-12));
    REQUIRE(sp["thruster_fault"].is_null());  // every thruster silent is an empty tank, not one thruster's fault
    REQUIRE_THAT(r.out, Catch::Contains("sphere " + std::to_string(sp["id"].get<int>()) + ": ran out of propellant at t = "));
  }
  // A full tank on the same table: no empty time, and less propellant than the tank holds.
  const auto full = sim("run " + example("example2_formation.yaml") + " --quiet --out " + (s.path / "full").string());
  const nlohmann::json full_summary = summary(s.path / "full");  // kept: the loop below reads into it
  for (const auto& sp : full_summary["spheres"]) {
    REQUIRE(sp["tank_empty_at_s"].is_null());
    REQUIRE(sp["propellant_used_kg"].get<double>() < 0.172);
  }
}

TEST_CASE("run warns before hours of the thesis filter, which estimates no gyro biases, and not with the MEKF",
          "[apps][run][failures]") {
  // The warning comes from the duration limit and the filter, before the flight: the table ends
  // when its test does.
  Scratch s("filter");
  const std::string table = data("exec_hold.yaml");
  const auto thesis = sim("run " + table + " --set simulation.duration_limit=10000 --quiet --out " + (s.path / "thesis").string());
  INFO(thesis.out);
  REQUIRE(thesis.exit_code == 0);
  REQUIRE_THAT(thesis.out, Catch::Contains("warning: the thesis filter estimates no gyro biases") &&
                               Catch::Contains("for a duration limit of 10000 s fly pads: {filter: mekf}"));
  const std::string mekf_table = (s.path / "exec_hold_mekf.yaml").string();  // the same table flying the MEKF
  std::ofstream(mekf_table) << spheres::test::read_text(table) << "pads: {filter: mekf}\n";
  const auto mekf = sim("run " + mekf_table + " --set simulation.duration_limit=10000 --quiet --out " + (s.path / "mekf").string());
  INFO(mekf.out);
  REQUIRE(mekf.exit_code == 0);
  REQUIRE_THAT(mekf.out, !Catch::Contains("warning: the thesis filter"));
  const auto short_run = sim("run " + table + " --set simulation.duration_limit=7200 --quiet --out " + (s.path / "short").string());
  REQUIRE(short_run.exit_code == 0);
  REQUIRE_THAT(short_run.out, !Catch::Contains("warning: the thesis filter"));
}
