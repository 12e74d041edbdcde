// The HIL wires across two hosts: two network namespaces this test creates,
// joined by a veth pair of its own, stand in for two machines. sphere_plant runs in one with
// --interface A --peer B, sphere_exec and sphere_ctl --script in the other with --interface B
// --peer A, started as sphere_hil starts them (same arguments, plus the two options), each via
// `ip netns exec`. Their telemetry must be byte for byte what sphere_sim run writes.
//
// Nothing here addresses anything but the namespaces' own addresses and loopback: the namespaces
// have no route out, the veth never exists outside them, and both are deleted whatever happens
// (RAII). Every process is stopped by its own PID (`ip netns exec` execs the program in place, so
// the PID spawn() returns is the program's). Without root, or where `ip netns` is not permitted,
// the test is skipped with a warning. A second test checks the command line of the three
// programs: --interface without udp, --peer without --interface and bad addresses exit with 2.
#include <catch2/catch.hpp>

#include <sys/types.h>
#include <unistd.h>

#include <deque>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "process.hpp"
#include "../support/scratch.hpp"

namespace fs = std::filesystem;
using namespace spheres::test;

namespace {

const std::string kConfig = SPHERES_SOURCE_CONFIG_DIR;
const std::string kSim = SPHERE_SIM_EXE;
const std::string kPlant = SPHERE_PLANT_EXE;
const std::string kExec = SPHERE_EXEC_EXE;
const std::string kCtl = SPHERE_CTL_EXE;
constexpr int kDomain = 121;
constexpr auto kRunTimeout = std::chrono::milliseconds(180000);
constexpr auto kIpTimeout = std::chrono::milliseconds(20000);

std::string scratch(const std::string& name) { return ::spheres::test::scratch_dir("spheres_hil_netns", name); }

std::string find_ip() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"})
    if (access(p, X_OK) == 0) return p;
  return "";
}

std::set<std::string> csvs(const std::string& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".csv") out.insert(e.path().filename().string());
  return out;
}

/// Two network namespaces joined by a veth pair, each end with an address of one /24 and `lo` up;
/// the destructor deletes both namespaces (and so the veth) whatever was made.
class NetnsPair {
 public:
  NetnsPair(std::string ip, const std::string& dir) : ip_(std::move(ip)), dir_(dir) {
    const std::string id = std::to_string(getpid());
    ns_[0] = "spheres_hil_" + id + "_a";
    ns_[1] = "spheres_hil_" + id + "_b";
    dev_[0] = "sphA" + id;  // interface names hold at most 15 characters: a PID has at most 7 digits
    dev_[1] = "sphB" + id;
    const std::string net = "10.213." + std::to_string(getpid() % 250 + 1) + ".";
    addr_[0] = net + "1";
    addr_[1] = net + "2";
  }
  ~NetnsPair() {
    for (int i = 1; i >= 0; --i)
      if (made_[i]) ip({"netns", "del", ns_[i]});
  }
  NetnsPair(const NetnsPair&) = delete;
  NetnsPair& operator=(const NetnsPair&) = delete;

  /// Creates the namespaces; false (with `error`) when this machine does not let us.
  bool make_namespaces(std::string& error) {
    for (int i = 0; i < 2; ++i) {
      if (!ip({"netns", "add", ns_[i]})) {
        error = "ip netns add " + ns_[i] + ": " + last_error_;
        return false;
      }
      made_[i] = true;
    }
    return true;
  }
  /// The veth pair (created inside the namespaces: it never appears in this host's namespace),
  /// the addresses, every link up.
  bool connect(std::string& error) {
    const std::vector<std::vector<std::string>> steps = {
        {"-n", ns_[0], "link", "add", dev_[0], "type", "veth", "peer", "name", dev_[1], "netns", ns_[1]},
        {"-n", ns_[0], "addr", "add", addr_[0] + "/24", "dev", dev_[0]},
        {"-n", ns_[1], "addr", "add", addr_[1] + "/24", "dev", dev_[1]},
        {"-n", ns_[0], "link", "set", "lo", "up"},
        {"-n", ns_[1], "link", "set", "lo", "up"},
        {"-n", ns_[0], "link", "set", dev_[0], "up"},
        {"-n", ns_[1], "link", "set", dev_[1], "up"},
    };
    for (const auto& s : steps)
      if (!ip(s)) {
        error = "ip";
        for (const auto& a : s) error += " " + a;
        error += ": " + last_error_;
        return false;
      }
    return true;
  }

  /// Waits until both veth ends are operationally up (their carrier comes asynchronously after
  /// `link set up`): Fast DDS only binds to interfaces that are running when a participant starts.
  bool wait_running(std::string& error) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    for (int i = 0; i < 2; ++i)
      for (;;) {
        if (!ip({"-n", ns_[i], "-o", "link", "show", "dev", dev_[i]})) {
          error = "ip -n " + ns_[i] + " link show " + dev_[i] + ": " + last_error_;
          return false;
        }
        const std::string state = read_file(dir_ + "/ip.out");
        if (state.find("state UP") != std::string::npos) break;
        if (std::chrono::steady_clock::now() >= until) {
          error = dev_[i] + " in " + ns_[i] + " is not up after 10 s: " + state;
          return false;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    return true;
  }

  /// `ip netns exec NS argv...` for namespace i.
  std::vector<std::string> in(int i, const std::vector<std::string>& argv) const {
    std::vector<std::string> a = {ip_, "netns", "exec", ns_[i]};
    a.insert(a.end(), argv.begin(), argv.end());
    return a;
  }
  /// Bytes sent and received on namespace i's veth end (its sysfs counters, read inside it).
  long long veth_bytes(int i) {
    long long total = 0;
    for (const char* dir : {"rx_bytes", "tx_bytes"}) {
      const std::string out = dir_ + "/counter.out";
      if (run(in(i, {"/bin/cat", "/sys/class/net/" + dev_[i] + "/statistics/" + dir}), out, dir_ + "/counter.err",
              kIpTimeout) != 0)
        return -1;
      total += std::stoll("0" + read_file(out));
    }
    return total;
  }
  const std::string& name(int i) const { return ns_[i]; }
  const std::string& address(int i) const { return addr_[i]; }

 private:
  bool ip(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {ip_};
    argv.insert(argv.end(), args.begin(), args.end());
    const int rc = run(argv, dir_ + "/ip.out", dir_ + "/ip.err", kIpTimeout);
    last_error_ = rc == -1 ? "timed out" : read_file(dir_ + "/ip.err");
    return rc == 0;
  }

  std::string ip_, dir_;
  std::string ns_[2], dev_[2], addr_[2];
  bool made_[2] = {false, false};
  std::string last_error_;
};

/// The processes a test started: each one still running is killed by its PID and reaped when the
/// guard goes (before the namespaces it runs in).
struct Started {
  std::deque<Proc> procs;  // a deque: references to its elements survive push_back
  Proc& start(const std::vector<std::string>& argv, const std::string& out, const std::string& err) {
    procs.push_back(spawn(argv, out, err));
    return procs.back();
  }
  ~Started() {
    for (Proc& p : procs) kill_and_reap(p);
  }
};

}  // namespace

TEST_CASE("netns two hosts: sphere_plant on one, sphere_exec and sphere_ctl on the other, fly as sphere_sim run",
          "[hil][process][netns]") {
  if (geteuid() != 0) {
    WARN("skipped: creating network namespaces needs root (this test runs as uid " << geteuid() << ")");
    return;
  }
  const std::string ip = find_ip();
  if (ip.empty()) {
    WARN("skipped: no `ip` command (Debian package iproute2)");
    return;
  }
  const std::string base = scratch("example1");
  std::vector<std::string> namespaces;
  {
    NetnsPair net(ip, base);
    namespaces = {net.name(0), net.name(1)};
    std::string error;
    if (!net.make_namespaces(error)) {
      WARN("skipped: `ip netns` is not permitted here: " << error);
      return;
    }
    if (!net.connect(error)) {
      WARN("skipped: cannot join the namespaces with a veth pair: " << error);
      return;
    }
    {
      const bool running = net.wait_running(error);
      INFO(error);
      REQUIRE(running);
    }
    const long long before = net.veth_bytes(0);

    const std::string table = kConfig + "/tests/example1_waypoints.yaml";
    const std::string sim = base + "/sim", hil = base + "/hil";
    REQUIRE(run({kSim, "run", table, "--out", sim, "--quiet"}, base + "/sim.out", base + "/sim.err", kRunTimeout) == 0);

    // As sphere_hil starts them (apps/sphere_hil/main.cpp), plus where each host is.
    auto wires = [&](int self, int other) {
      return std::vector<std::string>{"--domain",    std::to_string(kDomain), "--transport", "udp",
                                      "--interface", net.address(self),       "--peer",      net.address(other)};
    };
    auto with = [](std::vector<std::string> a, const std::vector<std::string>& b) {
      a.insert(a.end(), b.begin(), b.end());
      return a;
    };
    Started started;
    Proc& plant =
        started.start(net.in(0, with({kPlant, table, "--out", hil}, wires(0, 1))), base + "/plant.out", base + "/plant.err");
    Proc& exec = started.start(net.in(1, with({kExec, table, "--sphere", "1"}, wires(1, 0))), base + "/exec.out",
                               base + "/exec.err");
    Proc& ctl =
        started.start(net.in(1, with({kCtl, "--script", table}, wires(1, 0))), base + "/ctl.out", base + "/ctl.err");

    const bool plant_done = wait_for(plant, kRunTimeout);
    const bool exec_done = wait_for(exec, std::chrono::milliseconds(20000));
    const bool ctl_done = wait_for(ctl, std::chrono::milliseconds(20000));
    const long long after = net.veth_bytes(0);
    // Fast DDS logs on stdout, the programs on stderr.
    INFO("sphere_plant (" << net.name(0) << ", " << net.address(0) << "):\n"
                          << read_file(base + "/plant.out") << read_file(base + "/plant.err"));
    INFO("sphere_exec (" << net.name(1) << ", " << net.address(1) << "):\n"
                         << read_file(base + "/exec.out") << read_file(base + "/exec.err"));
    INFO("sphere_ctl (" << net.name(1) << ", " << net.address(1) << "):\n"
                        << read_file(base + "/ctl.out") << read_file(base + "/ctl.err"));
    REQUIRE(plant_done);
    CHECK(plant.status == 0);
    CHECK(exec_done);
    CHECK(exec.status == 0);
    CHECK(ctl_done);
    CHECK(ctl.status == 0);
    // The wires really crossed the veth: the plant's namespace has no other way to the nodes.
    CHECK(before >= 0);
    CHECK(after - before > 100000);

    REQUIRE(fs::is_directory(hil));
    const auto a = csvs(sim), b = csvs(hil);
    REQUIRE(!a.empty());
    CHECK(a == b);
    for (const auto& f : a) {
      INFO(f);
      const std::string x = read_file(sim + "/" + f), y = read_file(hil + "/" + f);
      CHECK(x.size() > 1000);
      CHECK(y.size() == x.size());
      CHECK((x == y));  // not the whole files in the report
    }
    const std::string summary = read_file(hil + "/summary.json");
    CHECK(summary.find("\"scheduler\": \"hil-lockstep\"") != std::string::npos);
    CHECK(summary.find("\"exit_code\": 0") != std::string::npos);
    CHECK(read_file(base + "/exec.err").find("revised") == std::string::npos);
  }
  // The guards ran: every process reaped, both namespaces (and with them the veth) gone.
  for (const auto& n : namespaces) CHECK_FALSE(fs::exists("/run/netns/" + n));
}

TEST_CASE("netns options: the HIL processes refuse --interface without udp and addresses that are not IPv4",
          "[hil][process][netns]") {
  const std::string base = scratch("cli");
  const std::string table = kConfig + "/tests/example1_waypoints.yaml";
  const std::vector<std::vector<std::string>> programs = {
      {kPlant, table}, {kExec, table, "--sphere", "1"}, {kCtl, "--script", table}};
  struct Case {
    std::vector<std::string> args;
    std::vector<std::string> said;  // in the error message
  };
  // Loopback addresses only: were a check to let one through, the process would stay on this host.
  const std::vector<Case> cases = {
      {{"--interface", "127.0.0.1"}, {"--interface", "--transport udp"}},
      {{"--transport", "shm", "--interface", "127.0.0.1"}, {"--interface", "--transport udp"}},
      {{"--transport", "udp", "--peer", "127.0.0.2"}, {"--peer", "--interface"}},
      {{"--transport", "udp", "--interface", "127.0.0"}, {"\"127.0.0\"", "IPv4"}},
      // The second --peer is the bad one: --peer repeats, one address each time.
      {{"--transport", "udp", "--interface", "127.0.0.1", "--peer", "127.0.0.2", "--peer", "127.0.0.300"},
       {"\"127.0.0.300\"", "peer"}},
      {{"--transport", "udp", "--interface", "127.0.0.1", "--peer", "239.1.2.3"}, {"\"239.1.2.3\"", "multicast"}},
  };
  int n = 0;
  for (const auto& program : programs)
    for (const auto& c : cases) {
      std::vector<std::string> argv = program;
      argv.insert(argv.end(), c.args.begin(), c.args.end());
      const std::string err = base + "/" + std::to_string(++n) + ".err";
      const int rc = run(argv, base + "/" + std::to_string(n) + ".out", err, std::chrono::milliseconds(30000));
      const std::string said = read_file(err);
      std::string line;
      for (const auto& a : argv) line += " " + a;
      INFO(line << "\n" << said);
      CHECK(rc == 2);
      for (const auto& s : c.said) CHECK_THAT(said, Catch::Contains(s));
    }
}
