// DDS Security on the HIL wires, in one process: a set made by
// apps/sphere_security/sphere_security; secured participants match and exchange samples (so the
// refusals below are refusals, not a broken set); a participant without a certificate, or with a
// certificate of another CA, matches nothing and hears nothing; a valid participant is refused
// every topic its permissions do not grant (sphere 2 cannot write sphere 1's valves or read its
// telemetry, only the ground writes ground commands, the monitor writes nothing); the file checks
// refuse a missing file and a private key others can read.
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include <catch2/catch.hpp>

#include "../support/private_dir.hpp"
#include "../support/run_command.hpp"
#include "spheres/hil/participant.hpp"

using namespace spheres::hil;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kScript = SPHERE_SECURITY_SCRIPT;

/// A fresh set in a private directory, made by the script as a user would.
struct Set {
  spheres::test::PrivateDir dir;
  std::string path = dir / "set";
  explicit Set(const std::string& extra = "") {
    const auto r = spheres::test::run_command(kScript + " " + path + " --quiet " + extra);
    INFO(r.out);
    REQUIRE(r.exit_code == 0);
  }
};

ParticipantOptions options(int domain, const std::string& name, const std::string& set, const std::string& identity) {
  ParticipantOptions o;
  o.domain_id = domain;
  o.transport = Transport::shm;
  o.name = name;
  if (!set.empty()) o.security = {set, identity};
  return o;
}

std::string refusal(const SecurityOptions& s) {
  try {
    check_security_files(s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

template <class F>
bool throws_runtime(F f) {
  try {
    f();
  } catch (const std::runtime_error&) {
    return true;
  }
  return false;
}

}  // namespace

TEST_CASE("sphere_security makes a set each identity's participant accepts, and refuses to overwrite it", "[hil][security]") {
  Set set;
  for (const char* id : {"plant", "s1", "s2", "s3", "ground", "monitor"}) {
    INFO(id);
    CHECK(refusal({set.path, id}).empty());
    struct stat st {};
    REQUIRE(stat((set.path + "/" + id + "/key.pem").c_str(), &st) == 0);
    CHECK((st.st_mode & 077) == 0);
    // The certificate chains to the set's CA (checked by openssl, independently of Fast DDS).
    const auto v = spheres::test::run_command("openssl verify -CAfile " + set.path + "/ca.pem " + set.path + "/" + id +
                                              "/cert.pem");
    CHECK(v.exit_code == 0);
  }
  const auto again = spheres::test::run_command(kScript + " " + set.path);
  CHECK(again.exit_code == 2);
  CHECK(again.out.find("not empty") != std::string::npos);
  CHECK(spheres::test::run_command(kScript + " " + set.path + " --force --quiet").exit_code == 0);
  CHECK(spheres::test::run_command(kScript + " " + (set.dir / "x") + " --spheres 4").exit_code == 2);
}

TEST_CASE("the security file checks name what is missing or exposed", "[hil][security]") {
  Set set("--spheres 2");
  CHECK(refusal({set.path + "/nowhere", "s1"}).find("no such directory") != std::string::npos);
  CHECK(refusal({set.path, "s3"}).find("no identity \"s3\"") != std::string::npos);  // made for two spheres
  CHECK(refusal({set.path, "../s1"}).find("is not a name") != std::string::npos);
  chmod((set.path + "/s1/key.pem").c_str(), 0644);
  const std::string exposed = refusal({set.path, "s1"});
  CHECK(exposed.find("s1/key.pem is readable by group or others") != std::string::npos);
  // The participant QoS checks the same before Fast DDS reads anything.
  CHECK_THROWS_AS(make_participant_qos(options(140, "x", set.path, "s1")), std::invalid_argument);
  const auto q = make_participant_qos(options(140, "x", set.path, "s2"));
  bool has_auth = false;
  for (const auto& p : q.properties().properties())
    if (p.name() == "dds.sec.auth.plugin" && p.value() == "builtin.PKI-DH") has_auth = true;
  CHECK(has_auth);
}

TEST_CASE("secured participants talk, and one without a certificate or of another CA hears and reaches nothing",
          "[hil][security]") {
  Set set, other;
  set_intraprocess_delivery(false);  // every participant is in this process: use the transport
  Participant plant(options(140, "test plant", set.path, "plant"));
  Participant s1(options(140, "test s1", set.path, "s1"));
  Participant bare(options(140, "test no certificate", "", ""));
  Participant foreign(options(140, "test other CA", other.path, "s1"));  // a genuine set, not this bed's

  Writer<Stream::imu> imu_out(plant, 1);
  Reader<Stream::imu> imu_in(s1, 1);
  Reader<Stream::imu> imu_bare(bare, 1), imu_foreign(foreign, 1);
  Reader<Stream::valves> valves_in(plant, 1);
  Writer<Stream::valves> valves_bare(bare, 1), valves_foreign(foreign, 1);

  REQUIRE(imu_out.wait_matched(1, 20s));  // the handshake done: the set works
  REQUIRE(imu_in.wait_matched(1, 5s));
  wire::ImuSample sample;
  sample.sphere(1);
  sample.seq(1);
  int got = 0, got_bare = 0, got_foreign = 0;
  const auto until = Clock::now() + 3s;
  while (Clock::now() < until) {
    imu_out.write(sample);
    valves_bare.write(wire::ValveCommand{});
    valves_foreign.write(wire::ValveCommand{});
    wire::ImuSample s;
    while (imu_in.take_one(s)) ++got;
    while (imu_bare.take_one(s)) ++got_bare;
    while (imu_foreign.take_one(s)) ++got_foreign;
    std::this_thread::sleep_for(10ms);
  }
  wire::ValveCommand v;
  int valves = 0;
  while (valves_in.take_one(v)) ++valves;
  CHECK(got > 100);
  CHECK(got_bare == 0);
  CHECK(got_foreign == 0);
  CHECK(valves == 0);
  CHECK(imu_out.matched() == 1);  // s1 only
  CHECK(valves_in.matched() == 0);
  CHECK(valves_bare.matched() == 0);
  CHECK(valves_foreign.matched() == 0);
}

TEST_CASE("a valid participant is refused every topic its permissions do not grant", "[hil][security]") {
  Set set;
  set_intraprocess_delivery(false);
  Participant s2(options(141, "test s2", set.path, "s2"));
  Participant monitor(options(141, "test monitor", set.path, "monitor"));
  Participant ground(options(141, "test ground", set.path, "ground"));
  // Its own: granted.
  CHECK_NOTHROW(Writer<Stream::valves>(s2, 2));
  CHECK_NOTHROW(Reader<Stream::imu>(s2, 2));
  CHECK_NOTHROW(Reader<Stream::heartbeat>(s2, 1));  // every heartbeat
  CHECK_NOTHROW(Writer<Stream::radio_tx>(ground, 0));
  CHECK_NOTHROW(Reader<Stream::telemetry>(monitor, 1));
  // Another sphere's valves and telemetry, the plant's sensors, the ground's commands: refused.
  CHECK(throws_runtime([&] { Writer<Stream::valves> w(s2, 1); }));
  CHECK(throws_runtime([&] { Reader<Stream::telemetry> r(s2, 1); }));
  CHECK(throws_runtime([&] { Writer<Stream::imu> w(s2, 2); }));
  CHECK(throws_runtime([&] { Writer<Stream::radio_tx> w(s2, 0); }));
  CHECK(throws_runtime([&] { Writer<Stream::status> w(monitor, 1); }));
  CHECK(throws_runtime([&] { Writer<Stream::radio_tx> w(monitor, 0); }));
  CHECK(throws_runtime([&] { Writer<Stream::valves> w(ground, 1); }));
}
