// `sphere_sim campaign TABLE --faults FILE --runs N [--jobs J] [--shard i/N] [--out DIR] [--hil]` and
// `sphere_sim merge OUT DIR...`: fault campaigns. Every fault of FILE (README, "Fault campaigns")
// is put into a copy of TABLE (its sphere's `faults:` list, edited through yaml-cpp) and flown
// with seeds 1..N, each run a `sphere_sim run` process of its own (J at a time, default: every
// core). One results table comes out — DIR/results.csv (a row per run: fault, seed, outcome,
// detection time, propellant, ...), DIR/campaign.json (outcome counts per fault) and
// DIR/campaign.png (apps/plot_campaign.py). `--shard i/N` flies only the runs whose index is
// i − 1 modulo N, so a batch system (GNU parallel, a Slurm array) spreads one campaign over
// machines; `merge` joins the shards' results.csv into one table, summary and plot. With `--hil`
// each run is `sphere_hil run --realtime` (sphere_plant and one sphere_exec per sphere over DDS, a
// domain of its own per concurrent run), and the fault `{type: exec_restart, at: T, down: D}` kills
// that sphere's sphere_exec with SIGKILL T s into the run and starts it again D s later.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "child_process.hpp"
#include "command.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/util/run_directory.hpp"

#ifndef SPHERES_PLOT_CAMPAIGN
#error "SPHERES_PLOT_CAMPAIGN must be defined by the build"
#endif

namespace spheres::app {
namespace {

namespace fs = std::filesystem;

struct Fault {
  std::string name;
  int sphere = 0;       // 0: nominal (no fault)
  YAML::Node entry;     // one element of a sphere's faults: list
  double at = 0.0;      // when it starts [s] (detection time is counted from here)
  bool exec_restart = false;  // not a plant fault: sphere_hil --restart-exec (campaigns with --hil)
  double down = 0.5;          // exec_restart: seconds between the kill and the restart
};

struct CampaignOptions {
  std::string table, faults, out;
  int runs = 10;
  int jobs = 0;
  int shard = 1, shards = 1;
  bool hil = false;       // every run over DDS in real time (sphere_hil run --realtime)
  int domain_base = 200;  // --hil: concurrent run k uses DDS domain domain_base + k
};

// The faults file: {format: spheres-faults/1, faults: [{name, sphere, fault: {...}}, ...]}; an
// entry without `fault` is the nominal baseline. Each fault is checked by loading the table with
// it (the plant's loader gives the located error).
std::vector<Fault> read_faults_file(const std::string& path) {
  const config::Node root = config::Node::load_file(path);
  root.expect_keys({"format", "faults"});
  if (root.at("format").as_string() != "spheres-faults/1")
    root.at("format").fail("unsupported format '" + root.at("format").as_string() + "' (expected spheres-faults/1)");
  const config::Node list = root.at("faults");
  if (!list.is_sequence() || list.size() == 0) list.fail("expected a list of faults");
  std::vector<Fault> out;
  for (const config::Node& f : list.elements()) {
    f.expect_keys({"name", "sphere", "fault"});
    Fault x;
    x.name = f.at("name").as_string();
    if (x.name.empty() || x.name.find_first_of(",\"\n") != std::string::npos)
      f.at("name").fail("a fault's name is a non-empty text without commas, quotes or line breaks");
    for (const Fault& o : out)
      if (o.name == x.name) f.at("name").fail("fault '" + x.name + "' is listed twice");
    if (auto fault = f.find("fault")) {
      if (!fault->is_map()) fault->fail("expected one fault {type: ..., ...} as a sphere's faults: list takes it");
      x.sphere = f.at("sphere").as_int(1, 3);
      x.entry = YAML::Clone(fault->yaml());
      if (auto at = fault->find("at")) x.at = at->as_double(config::Range::non_negative());
      if (auto type = fault->find("type"); type && type->is_scalar() && type->as_string() == "exec_restart") {
        fault->expect_keys({"type", "at", "down"});
        x.exec_restart = true;
        x.at = fault->at("at").as_double(config::Range::positive());
        if (auto d = fault->find("down")) x.down = d->as_double(config::Range::closed(0.0, 60.0));
      }
    } else if (auto s = f.find("sphere")) {
      s->fail("'sphere' needs a 'fault'");
    }
    out.push_back(x);
  }
  return out;
}

// The table with `f` added to its sphere's faults (written next to the results).
std::string table_with(const std::string& table, const Fault& f, const std::string& path) {
  YAML::Node doc = YAML::LoadFile(table);
  if (f.sphere != 0 && !f.exec_restart) {  // exec_restart acts on the process, not in the table
    bool found = false;
    for (std::size_t i = 0; i < doc["spheres"].size(); ++i) {
      YAML::Node s = doc["spheres"][i];
      if (s["id"].as<int>() != f.sphere) continue;
      s["faults"].push_back(YAML::Clone(f.entry));
      found = true;
    }
    if (!found) throw config::ConfigError({path, 0, 0}, "", "fault '" + f.name + "': the table has no sphere " + std::to_string(f.sphere));
  }
  // Relative references (vehicle, testbed, plugins) stay those of the original table's folder.
  const fs::path base = fs::absolute(table).parent_path();
  for (const char* key : {"testbed", "vehicle"})
    if (doc[key] && doc[key].IsScalar()) {
      const std::string v = doc[key].as<std::string>();
      if (v.find('/') != std::string::npos || fs::path(v).extension() == ".yaml")
        if (fs::path(v).is_relative()) doc[key] = (base / v).string();
    }
  if (doc["plugins"] && doc["plugins"].IsSequence())
    for (std::size_t i = 0; i < doc["plugins"].size(); ++i)
      if (fs::path(doc["plugins"][i].as<std::string>()).is_relative())
        doc["plugins"][i] = (base / doc["plugins"][i].as<std::string>()).string();
  YAML::Emitter e;
  e << doc;
  std::ofstream(path) << e.c_str() << "\n";
  return path;
}

// --- one run's row ------------------------------------------------------------------------------
const char* const kColumns = "fault_index,fault,seed,outcome,exit_code,tests_completed,tests_expected,fault_detected,detected_thruster,"
                             "detection_time_s,propellant_used_kg,estimation_error_max_m,reacquisitions,left_volume,sim_seconds,"
                             "exec_lapsed_at_s,exec_back_at_s";

// What happened to the run, worst first: the estimator lost the sphere; the true shell touched a
// wall (collided); the flight software's own volume rule stopped it at the boundary (left the
// volume); a detected fault aborted it (aborted safely); it did not finish; it completed.
std::string outcome(const nlohmann::json& j) {
  if (j["run"].contains("error") && !j["run"]["error"].is_null() && !j["run"]["error"].get<std::string>().empty()) return "error";
  bool diverged = false, touched = false, rule = false, detected = false, unfinished = false;
  for (const auto& s : j["spheres"]) {
    diverged = diverged || s.value("estimator_diverged", false);
    touched = touched || s.value("left_volume", false);
    rule = rule || s.value("volume_rule_tripped", false);
    detected = detected || (s.contains("thruster_fault") && !s["thruster_fault"].is_null());
    unfinished = unfinished || s["tests_completed"].get<int>() < s["tests_expected"].get<int>();
  }
  if (diverged) return "estimator diverged";
  if (touched) return "collided";
  if (rule) return "left the volume";
  if (detected) return "aborted safely";
  if (unfinished || j["run"]["exit_code"].get<int>() != 0) return "did not finish";
  return "completed";
}

// Columns of results.csv used below (kColumns' order).
constexpr std::size_t kIndex = 0, kName = 1, kSeed = 2, kOutcome = 3, kDetection = 9, kPropellant = 10;

std::string row(std::size_t index, const Fault& f, int seed, int rc, const std::string& summary_path) {
  std::ifstream in(summary_path);
  if (!in) return fmt::format("{},{},{},no summary (exit {}),{},,,,,,,,,,,,", index, f.name, seed, rc, rc);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) return fmt::format("{},{},{},unreadable summary (exit {}),{},,,,,,,,,,,,", index, f.name, seed, rc, rc);
  // Over the HIL in real time: the first lapse of any executive's heartbeat (valves closed then)
  // and when it was back, plant seconds (sphere_plant's summary.json hil.spheres[].executive_lapses).
  std::string lapsed, back;
  if (j.contains("hil") && j["hil"].contains("spheres"))
    for (const auto& h : j["hil"]["spheres"])
      if (lapsed.empty() && h.contains("executive_lapses") && !h["executive_lapses"].empty()) {
        const auto& l = h["executive_lapses"][0];
        lapsed = fmt::format("{:.3f}", l["lapsed_at_s"].get<double>());
        if (!l["back_at_s"].is_null()) back = fmt::format("{:.3f}", l["back_at_s"].get<double>());
      }
  int completed = 0, expected = 0, thruster = 0, reacq = 0;
  double detected_at = -1.0, propellant = 0.0, err = 0.0;
  bool left = false;
  for (const auto& s : j["spheres"]) {
    completed += s["tests_completed"].get<int>();
    expected += s["tests_expected"].get<int>();
    propellant += s.value("propellant_used_kg", 0.0);
    err = std::max(err, s.value("estimation_error_max_m", 0.0));
    reacq += s.value("reacquisitions", 0);
    left = left || s.value("left_volume", false);
    if (s.contains("thruster_fault") && !s["thruster_fault"].is_null() && thruster == 0) {
      thruster = s["thruster_fault"]["thruster"].get<int>();
      detected_at = s["thruster_fault"]["detected_at_s"].get<double>();
    }
  }
  const std::string detection = thruster != 0 ? fmt::format("{:.3f}", detected_at - f.at) : "";
  return fmt::format("{},{},{},{},{},{},{},{},{},{},{:.6f},{:.4f},{},{},{:.1f},{},{}", index, f.name, seed, outcome(j), rc, completed,
                     expected, thruster != 0 ? "true" : "false", thruster != 0 ? std::to_string(thruster) : "", detection,
                     propellant, err, reacq, left ? "true" : "false", j["run"]["sim_seconds"].get<double>(), lapsed, back);
}

// --- results: table, summary, plot --------------------------------------------------------------
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

// Writes results.csv (rows sorted by fault, in the faults file's order, then seed), campaign.json
// and campaign.png into `dir`. Returns the exit code: 0.
int write_results(const fs::path& dir, std::vector<std::string> rows) {
  auto key = [](const std::string& r) {
    const auto c = split(r);
    return std::make_pair(std::stoi(c.at(kIndex)), std::stoi(c.at(kSeed)));
  };
  std::sort(rows.begin(), rows.end(), [&](const std::string& a, const std::string& b) { return key(a) < key(b); });
  std::vector<std::string> fault_order;
  for (const std::string& r : rows) {
    const std::string name = split(r).at(kName);
    if (std::find(fault_order.begin(), fault_order.end(), name) == fault_order.end()) fault_order.push_back(name);
  }
  {
    const fs::path csv = dir / "results.csv";
    std::ofstream out(csv);
    out << kColumns << "\n";
    for (const std::string& r : rows) out << r << "\n";
    if (!out.flush()) throw std::runtime_error("cannot write " + csv.string());
  }
  nlohmann::json summary = nlohmann::json::object();
  nlohmann::json per = nlohmann::json::array();
  for (const std::string& name : fault_order) {
    std::map<std::string, int> counts;
    std::vector<double> detection;
    double propellant = 0.0;
    int n = 0;
    for (const std::string& r : rows) {
      const auto c = split(r);
      if (c[kName] != name) continue;
      ++n;
      ++counts[c[kOutcome]];
      if (c.size() > kDetection && !c[kDetection].empty()) detection.push_back(std::stod(c[kDetection]));
      if (c.size() > kPropellant && !c[kPropellant].empty()) propellant += std::stod(c[kPropellant]);
    }
    std::sort(detection.begin(), detection.end());
    nlohmann::json d = nlohmann::json::object();
    if (!detection.empty())
      d = {{"detected", detection.size()}, {"median_s", detection[detection.size() / 2]}, {"max_s", detection.back()}};
    per.push_back({{"fault", name}, {"runs", n}, {"outcomes", counts}, {"detection", d},
                   {"propellant_used_kg_mean", n ? propellant / n : 0.0}});
  }
  summary["faults"] = per;
  summary["runs"] = rows.size();
  {
    std::ofstream out(dir / "campaign.json");
    out << summary.dump(2) << "\n";
    if (!out.flush()) throw std::runtime_error("cannot write " + (dir / "campaign.json").string());
  }
  const std::string plot = fmt::format("/usr/bin/python3 {} {} >/dev/null 2>&1", SPHERES_PLOT_CAMPAIGN, (dir / "results.csv").string());
  if (std::system(plot.c_str()) != 0) fmt::print(stderr, "campaign: note: the plot (apps/plot_campaign.py) failed; the table is written\n");
  fmt::print("{:<32} {:>5}  outcomes\n", "fault", "runs");
  for (const auto& f : per) {
    std::string o;
    for (const auto& [k, v] : f["outcomes"].items()) o += fmt::format("{}{} {}", o.empty() ? "" : ", ", v.get<int>(), k);
    if (!f["detection"].empty())
      o += fmt::format("; detected in {} runs, median {:.2f} s, max {:.2f} s", f["detection"]["detected"].get<int>(),
                       f["detection"]["median_s"].get<double>(), f["detection"]["max_s"].get<double>());
    fmt::print("{:<32} {:>5}  {}\n", f["fault"].get<std::string>(), f["runs"].get<int>(), o);
  }
  fmt::print("results in {}/results.csv, campaign.json, campaign.png\n", dir.string());
  return 0;
}

int campaign(const CampaignOptions& o) {
  const std::vector<Fault> faults = read_faults_file(o.faults);
  for (const Fault& f : faults)
    if (f.exec_restart && !o.hil)
      throw config::ConfigError({o.faults, 0, 0}, "", "fault '" + f.name + "': exec_restart kills a sphere_exec: it needs --hil");
  config::Node::load_file(o.table);  // a clear error for a missing or malformed table, before anything
  const fs::path dir = o.out.empty() ? fs::path("out") / ("campaign_" + fs::path(o.table).stem().string()) : fs::path(o.out);
  util::RunDirectory folder(dir.string(), util::RunDirectory::Reuse::RefuseNonEmpty, "--out");
  fs::create_directories(dir / "tables");
  fs::create_directories(dir / "runs");
  std::vector<std::string> tables;
  for (std::size_t k = 0; k < faults.size(); ++k)
    tables.push_back(table_with(o.table, faults[k], (dir / "tables" / ("fault" + std::to_string(k + 1) + ".yaml")).string()));
  // Every table is checked once here (`validate`), so a bad fault is one located error, not N runs.
  const std::string exe = self_exe();
  const std::string hil = o.hil ? sphere_hil_program() : std::string();
  for (std::size_t k = 0; k < faults.size(); ++k) {
    ChildProcess v({exe, "validate", tables[k]}, (dir / "tables" / ("fault" + std::to_string(k + 1) + ".validate.txt")).string());
    if (v.wait(120.0) != 0) {
      fmt::print(stderr, "error: fault '{}' makes a table that does not validate: {} (see {})\n", config::one_line(faults[k].name),
                 tables[k], (dir / "tables" / ("fault" + std::to_string(k + 1) + ".validate.txt")).string());
      return kExitBadInput;
    }
  }
  struct Job {
    std::size_t fault;
    int seed;
  };
  std::deque<Job> queue;
  std::size_t index = 0;
  for (std::size_t k = 0; k < faults.size(); ++k)
    for (int seed = 1; seed <= o.runs; ++seed, ++index)
      if (static_cast<int>(index % static_cast<std::size_t>(o.shards)) == o.shard - 1) queue.push_back({k, seed});
  const std::size_t total = queue.size();
  // Real-time runs need the cores they fly on (a plant and an executive per sphere): one at a time
  // unless told otherwise.
  const int jobs = o.jobs > 0 ? o.jobs : o.hil ? 1 : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  if (o.hil && o.domain_base + jobs - 1 > 232)
    throw std::runtime_error(fmt::format("--domain-base {} with {} runs at a time passes DDS domain 232", o.domain_base, jobs));
  fmt::print(stderr, "campaign: {} faults x {} seeds{}: {} runs, {} at a time\n", faults.size(), o.runs,
             o.shards > 1 ? fmt::format(" (shard {}/{})", o.shard, o.shards) : "", total, jobs);
  struct Running {
    Job job;
    std::unique_ptr<ChildProcess> proc;
    std::string out;
    int slot = 0;  // --hil: its DDS domain is domain_base + slot
  };
  std::vector<bool> slot_used(static_cast<std::size_t>(jobs), false);
  std::vector<Running> running;
  std::vector<std::string> rows;
  const bool progress = isatty(STDERR_FILENO) != 0;
  while (!queue.empty() || !running.empty()) {
    while (!queue.empty() && static_cast<int>(running.size()) < jobs) {
      const Job j = queue.front();
      queue.pop_front();
      const std::string out = (dir / "runs" / fmt::format("fault{}_seed{}", j.fault + 1, j.seed)).string();
      const int slot = static_cast<int>(std::find(slot_used.begin(), slot_used.end(), false) - slot_used.begin());
      slot_used[static_cast<std::size_t>(slot)] = true;
      std::vector<std::string> argv{exe, "run", tables[j.fault], "--seed", std::to_string(j.seed), "--quiet", "--out", out};
      if (o.hil) {
        argv = {hil, "run", tables[j.fault], "--realtime", "--seed", std::to_string(j.seed), "--quiet", "--out", out,
                "--domain", std::to_string(o.domain_base + slot)};
        const Fault& f = faults[j.fault];
        if (f.exec_restart) argv.insert(argv.end(), {"--restart-exec", fmt::format("{}@{}+{}", f.sphere, f.at, f.down)});
      }
      running.push_back({j, std::make_unique<ChildProcess>(argv, out + ".log"), out, slot});
    }
    for (auto it = running.begin(); it != running.end();) {
      if (!it->proc->poll()) {
        ++it;
        continue;
      }
      rows.push_back(row(it->job.fault + 1, faults[it->job.fault], it->job.seed, it->proc->status(), it->out + "/summary.json"));
      slot_used[static_cast<std::size_t>(it->slot)] = false;
      it = running.erase(it);
      if (progress) fmt::print(stderr, "\rcampaign: {}/{} runs done", rows.size(), total);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (progress) fmt::print(stderr, "\n");
  return write_results(dir, rows);
}

int merge(const std::string& out, const std::vector<std::string>& shards) {
  util::RunDirectory folder(out, util::RunDirectory::Reuse::RefuseNonEmpty, "merge OUT");
  std::vector<std::string> rows;
  for (const std::string& d : shards) {
    const fs::path csv = fs::path(d) / "results.csv";
    std::ifstream in(csv);
    if (!in) throw std::runtime_error("merge: no " + csv.string());
    std::string line;
    std::getline(in, line);
    if (line != kColumns) throw std::runtime_error("merge: " + csv.string() + " is not a campaign's results.csv (its header differs)");
    while (std::getline(in, line))
      if (!line.empty()) rows.push_back(line);
  }
  // A run given twice (the same shard named twice) is one run.
  std::sort(rows.begin(), rows.end());
  rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
  return write_results(out, rows);
}

}  // namespace

void add_campaign_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("campaign", "Fly a table with each fault of a faults file for N seeds, in parallel; one results table");
  auto o = std::make_shared<CampaignOptions>();
  auto shard = std::make_shared<std::string>();
  cmd->add_option("table", o->table, "maneuver table (YAML)")->required();
  cmd->add_option("--faults", o->faults, "faults file (YAML, format spheres-faults/1)")->required();
  cmd->add_option("--runs", o->runs, "seeds per fault (1..N, default 10)")->check(CLI::Range(1, 100000));
  cmd->add_option("--jobs", o->jobs, "runs at a time (default: every core)")->check(CLI::Range(1, 1024));
  cmd->add_option("--shard", *shard, "fly only shard i of N (i/N): runs whose index is i-1 modulo N");
  cmd->add_option("--out", o->out, "results folder (default out/campaign_<table>; must be new or empty)");
  cmd->add_flag("--hil", o->hil,
                "fly every run over DDS in real time (sphere_hil run --realtime; one at a time unless --jobs); "
                "allows the fault exec_restart");
  cmd->add_option("--domain-base", o->domain_base, "--hil: concurrent run k uses DDS domain BASE + k (default 200)")
      ->check(CLI::Range(0, 232));
  cmd->callback([&action, o, shard] {
    action = [o, shard]() -> int {
      if (!shard->empty()) {
        int i = 0, n = 0;
        char slash = 0, extra = 0;
        std::istringstream in(*shard);
        if (!(in >> i >> slash >> n) || slash != '/' || (in >> extra) || n < 1 || i < 1 || i > n) {
          fmt::print(stderr, "error: --shard: '{}' is not i/N with 1 <= i <= N\n", config::one_line(*shard));
          return kExitBadInput;
        }
        o->shard = i;
        o->shards = n;
      }
      return campaign(*o);
    };
  });
  auto* m = app.add_subcommand("merge", "Join the results of a campaign's shards into one table, summary and plot");
  auto out = std::make_shared<std::string>();
  auto dirs = std::make_shared<std::vector<std::string>>();
  m->add_option("out", *out, "folder for the merged results (must be new or empty)")->required();
  m->add_option("shards", *dirs, "the shards' result folders")->required();
  m->callback([&action, out, dirs] { action = [out, dirs] { return merge(*out, *dirs); }; });
}

}  // namespace spheres::app
