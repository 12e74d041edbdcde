// Multi-host options of the HIL participant: with an interface address and peers
// the participant QoS names those addresses and nothing else (no multicast, no loopback, the
// whitelist exactly the interface); shared memory with an interface, peers without one, and
// malformed or non-unicast addresses are refused, naming the bad value; a participant refuses an
// interface address this host does not have. Nothing here opens a socket but on 127.0.0.1 (the
// real two-host run is tests/hil_process/test_hil_netns.cpp, in network namespaces). Domain 97
// (the one participant made here) belongs to this file; the QoS-only tests name 120.
#include <catch2/catch.hpp>

#include <algorithm>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include "spheres/hil/participant.hpp"

using namespace spheres::hil;

namespace {

ParticipantOptions multihost(const std::string& interface_address, std::vector<std::string> peers) {
  ParticipantOptions o;
  o.domain_id = 120;
  o.transport = Transport::udp;
  o.name = "q";
  o.interface_address = interface_address;
  o.peers = std::move(peers);
  return o;
}

std::shared_ptr<eprosima::fastdds::rtps::UDPv4TransportDescriptor> udp_of(const eprosima::fastdds::dds::DomainParticipantQos& q) {
  REQUIRE(q.transport().user_transports.size() == 1);
  return std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(q.transport().user_transports[0]);
}

template <class List>
std::vector<std::string> addresses(const List& list) {
  std::vector<std::string> out;
  for (const auto& l : list) {
    INFO(locator_string(l));
    CHECK(l.kind == LOCATOR_KIND_UDPv4);
    CHECK(l.port == 0);  // Fast DDS fills in the domain's well-known ports
    out.push_back(locator_ipv4(l));
  }
  return out;
}

// What make_participant_qos says about `o`: "" when it accepts it.
std::string refusal(const ParticipantOptions& o) {
  try {
    make_participant_qos(o);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("with an interface and peers the participant QoS names only those addresses, unicast", "[hil][multihost]") {
  ParticipantOptions o = multihost("10.213.7.1", {"10.213.7.2", "192.168.40.3"});
  o.max_local_participants = 6;
  const auto q = make_participant_qos(o);
  CHECK_FALSE(q.transport().use_builtin_transports);
  const auto udp = udp_of(q);
  REQUIRE(udp != nullptr);
  CHECK(udp->interfaceWhiteList == std::vector<std::string>{"10.213.7.1"});
  CHECK(udp->TTL == 0);
  CHECK(udp->maxInitialPeersRange == 6);

  const auto& w = q.wire_protocol();
  CHECK(w.builtin.avoid_builtin_multicast);
  CHECK(w.builtin.metatrafficMulticastLocatorList.empty());
  CHECK(w.default_multicast_locator_list.empty());
  CHECK(addresses(w.builtin.metatrafficUnicastLocatorList) == std::vector<std::string>{"10.213.7.1"});
  CHECK(addresses(w.default_unicast_locator_list) == std::vector<std::string>{"10.213.7.1"});
  // Initial peers: this host's own address (its other participants) and each peer, once.
  const auto peers = addresses(w.builtin.initialPeersList);
  CHECK(peers.size() == 3);
  CHECK(std::set<std::string>(peers.begin(), peers.end()) ==
        std::set<std::string>{"10.213.7.1", "10.213.7.2", "192.168.40.3"});

  // Every locator the QoS names: one of the three addresses, never multicast, never loopback.
  const auto all = qos_locators(q);
  CHECK(all.size() == 5);
  for (const auto& l : all) {
    INFO(locator_string(l));
    CHECK(l.kind == LOCATOR_KIND_UDPv4);
    CHECK_FALSE(is_multicast(l));
    CHECK_FALSE(is_host_local(l));
    const std::string a = locator_ipv4(l);
    CHECK((a == "10.213.7.1" || a == "10.213.7.2" || a == "192.168.40.3"));
  }
}

TEST_CASE("a peer named twice, or this host's own address as a peer, is one initial peer", "[hil][multihost]") {
  const auto q = make_participant_qos(multihost("10.213.7.2", {"10.213.7.1", "10.213.7.2", "10.213.7.1"}));
  CHECK(addresses(q.wire_protocol().builtin.initialPeersList) == std::vector<std::string>{"10.213.7.2", "10.213.7.1"});
}

TEST_CASE("an interface without peers talks to this host's address only", "[hil][multihost]") {
  const auto q = make_participant_qos(multihost("172.16.9.4", {}));
  const auto udp = udp_of(q);
  REQUIRE(udp != nullptr);
  CHECK(udp->interfaceWhiteList == std::vector<std::string>{"172.16.9.4"});
  CHECK(addresses(q.wire_protocol().builtin.initialPeersList) == std::vector<std::string>{"172.16.9.4"});
  for (const auto& l : qos_locators(q)) CHECK(locator_ipv4(l) == "172.16.9.4");
}

TEST_CASE("without an interface the udp QoS stays on 127.0.0.1, as with the interface 127.0.0.1", "[hil][multihost]") {
  ParticipantOptions d;
  d.transport = Transport::udp;
  CHECK(d.interface_address.empty());
  CHECK(d.peers.empty());
  for (const auto& o : {d, multihost("127.0.0.1", {})}) {
    const auto q = make_participant_qos(o);
    const auto udp = udp_of(q);
    REQUIRE(udp != nullptr);
    CHECK(udp->interfaceWhiteList == std::vector<std::string>{"127.0.0.1"});
    const auto all = qos_locators(q);
    CHECK(all.size() == 3);
    for (const auto& l : all) {
      INFO(locator_string(l));
      CHECK(is_host_local(l));
      CHECK(locator_ipv4(l) == "127.0.0.1");
    }
  }
}

TEST_CASE("shared memory with an interface or peers, and peers without an interface, are refused", "[hil][multihost]") {
  ParticipantOptions o = multihost("10.213.7.1", {});
  o.transport = Transport::shm;
  std::string why = refusal(o);
  CHECK_THAT(why, Catch::Contains("10.213.7.1") && Catch::Contains("udp"));

  o = multihost("", {"10.213.7.2"});
  o.transport = Transport::shm;
  why = refusal(o);
  CHECK_THAT(why, Catch::Contains("10.213.7.2") && Catch::Contains("udp"));

  why = refusal(multihost("", {"10.213.7.2"}));
  CHECK_THAT(why, Catch::Contains("10.213.7.2") && Catch::Contains("interface"));

  // The same options with udp and an interface are fine: the refusals above are about the
  // combination, not the addresses.
  CHECK(refusal(multihost("10.213.7.1", {"10.213.7.2"})).empty());
}

TEST_CASE("an interface or peer that is not a unicast IPv4 address is refused, naming it", "[hil][multihost]") {
  const std::vector<std::string> bad = {
      "10.213.7",      "10.213.7.1.5", "256.1.1.1",   "10.213.07.1", " 10.213.7.1", "10.213.7.1 ",
      "10.213.7.1/24", "1..2.3",       "-1.2.3.4",    "+1.2.3.4",    "1.2.3.4.",    "0x0a.1.2.3",
      "1234.1.1.1",    "localhost",    "::1",         "0.0.0.0",     "224.0.0.1",   "239.255.0.1",
      "240.0.0.1",     "255.255.255.255"};
  for (const auto& a : bad) {
    INFO("address \"" << a << "\"");
    const std::string as_interface = refusal(multihost(a, {"10.213.7.2"}));
    CHECK_THAT(as_interface, Catch::Contains("\"" + a + "\"") && Catch::Contains("interface"));
    const std::string as_peer = refusal(multihost("10.213.7.1", {"10.213.7.2", a}));
    CHECK_THAT(as_peer, Catch::Contains("\"" + a + "\"") && Catch::Contains("peer"));
  }
  CHECK_THAT(refusal(multihost("10.213.7.1", {""})), Catch::Contains("peer \"\""));
  // Edge values that are unicast addresses are accepted.
  for (const auto& a : {"1.0.0.0", "10.0.0.255", "192.168.100.200", "223.255.255.254"}) {
    INFO(a);
    CHECK(refusal(multihost(a, {"10.213.7.2"})).empty());
    CHECK(refusal(multihost("10.213.7.1", {a})).empty());
  }
}

TEST_CASE("a participant refuses an interface address this host does not have, before Fast DDS starts", "[hil][multihost]") {
  // 192.0.2.1 (TEST-NET-1, RFC 5737) is on no host: the check comes before any DDS entity exists,
  // so nothing is bound or sent. Fast DDS itself would log an error and bind to 192.0.2.0.
  ParticipantOptions o = multihost("192.0.2.1", {"192.0.2.2"});
  o.domain_id = 97;
  try {
    Participant p(o);
    FAIL("a participant started on 192.0.2.1");
  } catch (const std::runtime_error& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("192.0.2.1") && Catch::Contains("not an address of this host"));
  }
  // The same check passes for an address this host has (loopback is up and running).
  o = multihost("127.0.0.1", {});
  o.domain_id = 97;
  Participant p(o);
  CHECK(p.options().interface_address == "127.0.0.1");
  const auto udp = udp_of(p.qos());
  REQUIRE(udp != nullptr);
  CHECK(udp->interfaceWhiteList == std::vector<std::string>{"127.0.0.1"});
}
