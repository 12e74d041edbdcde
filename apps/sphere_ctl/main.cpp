// sphere_ctl: the laptop control panel of Section 5.2 on the HIL wires (docs/DESIGN.md §7).
//   sphere_ctl [--domain D] [--transport shm|udp]
//       the panel (panel.hpp) of a real-time session: type on, enable, begin T, abort, off [N];
//       a live status line per sphere every second.
//   sphere_ctl --script TABLE [--realtime] [--domain D] [--transport shm|udp]
//       plays the table's ground script in lockstep with sphere_plant (what sphere_hil runs), or
//       in real time.
//   either with --view [--table TABLE] [--view-port P] [--view-dir DIR]: the telemetry the ground
//       hears, drawn live in the browser by sphere_view (view_feed.hpp); TABLE (default: the
//       script) gives the room, beacons and spheres.
// Exit codes: 0 the run ended, 1 the plant vanished, 2 bad input, 130/143 stopped by a signal.
#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>

#include <fmt/core.h>

#include <iostream>

#include "children.hpp"
#include "ground_link.hpp"
#include "simulation.hpp"
#include "spheres/sci/plan_checks.hpp"
#include "panel.hpp"
#include "node_options.hpp"
#include "spheres/config/yaml_node.hpp"
#include "spheres/executive/flight_software.hpp"
#include "view_feed.hpp"

namespace {

using namespace spheres;

// --view: a folder the feed writes the rows it hears into, and sphere_view following it. Both end
// with sphere_ctl: the viewer first (by its PID), then the feed; a temporary folder goes last.
class View {
 public:
  View(const std::string& table, int port, std::string dir) : dir_(std::move(dir)), temporary_(dir_.empty()) {
    if (temporary_) {
      std::string templ = (std::filesystem::temp_directory_path() / "sphere_ctl_view.XXXXXX").string();
      if (!mkdtemp(templ.data())) throw std::runtime_error("cannot make a temporary folder for the view");
      dir_ = templ;
    }
    children_.start("sphere_view", {hilnode::find_program("sphere_view"), dir_, "--follow", "--port", std::to_string(port),
                                    "--table", table});
    fmt::print("view: http://127.0.0.1:{}/ (the telemetry the ground hears, in {})\n", port, dir_);
    std::fflush(stdout);
  }
  /// The feed's readers belong to `participant`: unfollow() (or the View's end) before it ends.
  void follow(hil::Participant& participant) { feed_ = std::make_unique<hilnode::ViewFeed>(participant, dir_); }
  void unfollow() { feed_.reset(); }
  ~View() {
    children_.stop_all(std::chrono::milliseconds(2000));
    if (feed_ && !feed_->error().empty()) fmt::print(stderr, "sphere_ctl: the view's files: {}\n", feed_->error());
    if (feed_ && feed_->rejected() > 0)
      fmt::print(stderr, "sphere_ctl: the view dropped {} telemetry samples no sphere could send\n", feed_->rejected());
    feed_.reset();
    std::error_code ec;
    if (temporary_) std::filesystem::remove_all(dir_, ec);
  }
  View(const View&) = delete;
  View& operator=(const View&) = delete;

 private:
  std::string dir_;
  bool temporary_;
  std::unique_ptr<hilnode::ViewFeed> feed_;
  hilnode::Children children_;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace spheres;
  CLI::App app{"the test bed's control panel (Section 5.2) on the HIL wires", "sphere_ctl"};
  std::string script;
  double wait_peers = 20.0;
  double node_timeout = 30.0;
  bool realtime = false;
  hilnode::WireOptions wires;
  bool view = false;
  int view_port = 8765;
  std::string view_table, view_dir;
  app.add_option("--script", script, "play this maneuver table's ground script (else: the interactive panel)")
      ->check(CLI::ExistingFile);
  app.add_flag("--realtime", realtime, "play the script in real time (sphere_plant --realtime)");
  app.add_option("--wait-peers", wait_peers, "seconds to wait for sphere_plant at start, and for the sphere a command names")->check(CLI::Range(0.1, 3600.0));
  app.add_option("--node-timeout", node_timeout, "seconds sphere_plant may make no progress before the run counts as hung")
      ->check(CLI::Range(1.0, 3600.0));
  app.add_flag("--view", view, "follow the session in the browser: the telemetry this ground hears, drawn by sphere_view on 127.0.0.1");
  app.add_option("--view-port", view_port, "port of the view (default 8765)")->check(CLI::Range(1, 65535));
  app.add_option("--table", view_table, "with --view: the table the session flies, for its room, beacons and spheres (default: --script)")
      ->check(CLI::ExistingFile);
  app.add_option("--view-dir", view_dir, "with --view: folder for the rows the view draws (default: a temporary one, removed at exit)");
  hilnode::add_wire_options(app, wires);
  if (const auto rc = hilnode::parse_command_line(app, argc, argv)) return *rc;
  const std::atomic<bool>& stop = hilnode::install_stop_signals();
  return hilnode::guarded_main("sphere_ctl", [&] {
    const std::string table = view_table.empty() ? script : view_table;
    if (view && table.empty())
      return hilnode::bad_environment("sphere_ctl", "--view needs --table TABLE (the table the session flies) or --script");
    if (!view && (!view_table.empty() || !view_dir.empty()))
      return hilnode::bad_environment("sphere_ctl", "--table and --view-dir go with --view");
    if (view) {
      const config::Node root = config::Node::load_file(table);
      exec::FlightSoftware checked(root);  // the view's table loads as a flight would (located errors)
    }
    // The view's readers belong to the participant: it is made after it and ends before it.
    if (script.empty()) {
      hil::Participant participant(wires.participant("sphere_ctl panel", "ground"));
      std::unique_ptr<View> shown;
      if (view) {
        shown = std::make_unique<View>(table, view_port, view_dir);
        shown->follow(participant);
      }
      const int rc = hilnode::run_panel(participant, std::cin, stop, wait_peers);
      shown.reset();
      return stop.load() ? 128 + hilnode::stop_signal() : rc;
    }
    const config::Node root = config::Node::load_file(script);
    exec::FlightSoftware flight(root);
    sci::check_ground_script(flight.plan(), sim::read_run_limits(root).duration_limit);  // as sphere_sim run checks it
    // Declared in this order so that they end in the reverse one: the station, the link, the view's
    // feed, then the participant they all use.
    std::unique_ptr<hil::Participant> participant;
    std::unique_ptr<View> shown;
    if (view) shown = std::make_unique<View>(table, view_port, view_dir);
    std::unique_ptr<hilnode::GroundLink> link;
    std::unique_ptr<exec::GroundStation> station;
    // Under DDS Security the join waits for a handshake with the plant, and one was seen never to
    // finish within the 20 s of --wait-peers under the test suite's load (Fast DDS 2.9.1; the
    // plant's README, "DDS Security"). As sphere_exec does, a secured sphere_ctl not joined within
    // kSecureJoinAttempt starts over with a new participant (a new GUID, fresh handshakes); the last
    // attempt gets what is left of --wait-peers. Nothing has flown then: the plant starts only once
    // every node's endpoints match, and it counts the ground's current matches, not past ones.
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long long>(wait_peers * 1000.0));
    for (int attempt = 1;; ++attempt) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      const bool last = !wires.secure || left <= hilnode::kSecureJoinAttempt;
      station.reset();
      link.reset();
      if (shown) shown->unfollow();
      participant = std::make_unique<hil::Participant>(wires.participant("sphere_ctl", "ground"));
      if (shown) shown->follow(*participant);
      link = std::make_unique<hilnode::GroundLink>(*participant, realtime);
      link->set_progress_timeout(std::chrono::milliseconds(static_cast<long long>(node_timeout * 1000.0)));
      station = std::make_unique<exec::GroundStation>(flight.plan().ground(), *link, flight.plan().participants());
      if (link->wait_plant(last ? std::max(left, std::chrono::milliseconds(1)) : hilnode::kSecureJoinAttempt)) break;
      if (stop.load()) return 128 + hilnode::stop_signal();
      if (last)
        return hilnode::bad_environment("sphere_ctl", fmt::format("no sphere_plant on domain {} within {} s", wires.domain, wait_peers));
      fmt::print(stderr, "sphere_ctl: not joined after {} s under DDS Security: starting over with a new participant\n",
                 static_cast<double>(attempt * hilnode::kSecureJoinAttempt.count()) / 1000.0);
    }
    std::string error;
    if (!(realtime ? link->play_realtime(*station, stop, error) : link->play(*station, stop, error))) {
      if (stop.load()) return 128 + hilnode::stop_signal();
      fmt::print(stderr, "sphere_ctl: {}\n", error);
      hilnode::exit_on_teardown_failure("sphere_ctl", 1);
      return 1;
    }
    link->wait_plant_gone(std::chrono::seconds(10));
    return 0;
  });
}
