// Fast DDS 2.9 participant, writers and readers of the HIL wires (include/spheres/hil/participant.hpp).
#include "spheres/hil/participant.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <pthread.h>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <sched.h>

#include <algorithm>
#include <array>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/dds/topic/qos/TopicQos.hpp>
#include <fastdds/rtps/builtin/data/ParticipantProxyData.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "spheres/hil/spheres_hilPubSubTypes.h"  // generated
#include "spheres/hil/type_support.hpp"

#if defined(__SANITIZE_ADDRESS__)
// Under AddressSanitizer (SPHERES_SANITIZE): Debian's libfastrtps 2.9.1 itself allocates its
// statistics::StatisticsReaderImpl (64 bytes) and deletes it as an RTPSReader (56 bytes) whenever
// a DataReader is deleted, which ASan reports as new-delete-type-mismatch and aborts on. The bug
// is inside the library (uninstrumented), so every program that links these wires turns that one
// check off by default; ASAN_OPTIONS from the environment still overrides.
extern "C" const char* __asan_default_options() { return "new_delete_type_mismatch=0"; }
#endif

namespace spheres::hil {

namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::rtps::IPLocator;
using ReturnCode = eprosima::fastrtps::types::ReturnCode_t;

namespace {

// Runs `f` on a thread of the normal (SCHED_OTHER) policy: the caller's when it already is one,
// else a helper thread that drops to SCHED_OTHER first. Exceptions reach the caller.
void at_normal_priority(const std::function<void()>& f) {
  int policy = SCHED_OTHER;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0 || policy == SCHED_OTHER ||
      policy == SCHED_BATCH || policy == SCHED_IDLE) {
    f();
    return;
  }
  std::exception_ptr error;
  std::thread helper([&] {
    sched_param normal{};
    normal.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);  // lowering needs no privilege
    try {
      f();
    } catch (...) {
      error = std::current_exception();
    }
  });
  helper.join();
  if (error) std::rethrow_exception(error);
}

Duration_t millis(std::int32_t ms) {
  return Duration_t(ms / 1000, static_cast<std::uint32_t>(ms % 1000) * 1000000U);
}

using Ipv4 = std::array<std::uint8_t, 4>;

Locator udp_locator(const Ipv4& a) {
  Locator l;
  l.kind = LOCATOR_KIND_UDPv4;
  IPLocator::setIPv4(l, a[0], a[1], a[2], a[3]);
  l.port = 0;  // Fast DDS fills in the well-known port of the domain and participant
  return l;
}

// Strict dotted quad: four decimal parts 0..255 of 1-3 digits, no sign, no leading zero (inet_aton
// would read "010" as octal and "10.1" as 10.0.0.1), nothing around it.
bool parse_dotted_quad(const std::string& text, Ipv4& out) {
  std::size_t i = 0;
  for (int part = 0; part < 4; ++part) {
    if (part > 0) {
      if (i >= text.size() || text[i] != '.') return false;
      ++i;
    }
    const std::size_t begin = i;
    int value = 0;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9' && i - begin < 3) value = value * 10 + (text[i++] - '0');
    const std::size_t digits = i - begin;
    if (digits == 0 || value > 255 || (digits > 1 && text[begin] == '0')) return false;
    out[static_cast<std::size_t>(part)] = static_cast<std::uint8_t>(value);
  }
  return i == text.size();
}

// A unicast IPv4 address one host can have and another can send to, or std::invalid_argument
// naming `what` and the value.
Ipv4 unicast_ipv4(const std::string& text, const char* what) {
  Ipv4 a{};
  if (!parse_dotted_quad(text, a))
    throw std::invalid_argument(std::string("spheres::hil: ") + what + " \"" + text +
                                "\" is not an IPv4 address a.b.c.d");
  if (a == Ipv4{0, 0, 0, 0})
    throw std::invalid_argument(std::string("spheres::hil: ") + what + " \"" + text +
                                "\" is the unspecified address (every interface); name one interface's address");
  if (a[0] >= 224)
    throw std::invalid_argument(std::string("spheres::hil: ") + what + " \"" + text +
                                (a[0] < 240 ? "\" is a multicast address; the wires are unicast only"
                                            : "\" is a reserved or broadcast address, not a host's"));
  return a;
}

template <class List>
void append(std::vector<Locator>& out, const List& list) {
  for (const auto& l : list) out.push_back(l);
}

void append_external(std::vector<Locator>& out, const eprosima::fastdds::rtps::ExternalLocators& ext) {
  for (const auto& by_externality : ext)
    for (const auto& by_cost : by_externality.second)
      for (const auto& l : by_cost.second) out.push_back(l);
}

// Every wire type, registered on each participant (checked deserialize: type_support.hpp).
void register_types(dds::DomainParticipant* p) {
  const std::vector<dds::TypeSupport> types = wire_type_supports();
  for (const auto& t : types)
    if (t.register_type(p) != ReturnCode::RETCODE_OK)
      throw std::runtime_error("spheres::hil: cannot register DDS type " + t.get_type_name());
  for (int i = 0; i < kStreamCount; ++i) {
    const auto s = static_cast<Stream>(i);
    if (!p->find_type(stream_type_name(s)))
      throw std::logic_error(std::string("spheres::hil: stream ") + stream_name(s) + " names unknown type " +
                             stream_type_name(s));
  }
}

// Fast DDS 2.9's UDPv4 transport keeps only whitelisted addresses of interfaces that are up and
// running when the participant is created; when none is left it logs an error (on stdout) and
// binds to 192.0.2.0, so the participant would start and never hear anyone. Refuse that instead:
// `address` must belong to an interface of this host that is up and running (a link just set up
// may take a moment to be running: its carrier comes asynchronously).
void require_running_interface(const std::string& address) {
  in_addr want{};
  if (inet_pton(AF_INET, address.c_str(), &want) != 1) return;  // make_participant_qos refused it already
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return;  // cannot tell: let Fast DDS try
  bool found = false, running = false;
  std::string name;
  for (const ifaddrs* i = list; i; i = i->ifa_next) {
    if (!i->ifa_addr || i->ifa_addr->sa_family != AF_INET) continue;
    if (reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr != want.s_addr) continue;
    found = true;
    name = i->ifa_name ? i->ifa_name : "";
    running = running || ((i->ifa_flags & IFF_UP) && (i->ifa_flags & IFF_RUNNING));
  }
  freeifaddrs(list);
  if (!found)
    throw std::runtime_error("spheres::hil: interface address " + address +
                             " is not an address of this host (see `ip -4 addr`)");
  if (!running)
    throw std::runtime_error("spheres::hil: interface " + name + " (" + address +
                             ") is not up and running (no carrier?); Fast DDS would use none");
}

}  // namespace

// ---- names and locators -------------------------------------------------------------------------

const char* transport_name(Transport t) { return t == Transport::shm ? "shm" : "udp"; }

bool parse_transport(std::string_view text, Transport& out) {
  if (text == "shm") {
    out = Transport::shm;
    return true;
  }
  if (text == "udp") {
    out = Transport::udp;
    return true;
  }
  return false;
}

bool is_multicast(const Locator& l) {
  return (l.kind == LOCATOR_KIND_UDPv4 || l.kind == LOCATOR_KIND_UDPv6 || l.kind == LOCATOR_KIND_TCPv4 ||
          l.kind == LOCATOR_KIND_TCPv6) &&
         IPLocator::isMulticast(l);
}

bool is_host_local(const Locator& l) {
  if (l.kind == LOCATOR_KIND_SHM) return true;
  if (l.kind != LOCATOR_KIND_UDPv4) return false;
  const auto* a = IPLocator::getIPv4(l);
  return a[0] == 127 && a[1] == 0 && a[2] == 0 && a[3] == 1;
}

std::string locator_ipv4(const Locator& l) {
  if (l.kind != LOCATOR_KIND_UDPv4 && l.kind != LOCATOR_KIND_TCPv4) return "";
  const auto* a = IPLocator::getIPv4(l);
  return std::to_string(a[0]) + "." + std::to_string(a[1]) + "." + std::to_string(a[2]) + "." + std::to_string(a[3]);
}

std::string locator_string(const Locator& l) {
  std::ostringstream s;
  s << l;
  return s.str();
}

std::vector<Locator> qos_locators(const dds::DomainParticipantQos& qos) {
  std::vector<Locator> out;
  const auto& w = qos.wire_protocol();
  append(out, w.builtin.metatrafficUnicastLocatorList);
  append(out, w.builtin.metatrafficMulticastLocatorList);
  append(out, w.builtin.initialPeersList);
  append(out, w.default_unicast_locator_list);
  append(out, w.default_multicast_locator_list);
  append_external(out, w.builtin.metatraffic_external_unicast_locators);
  append_external(out, w.default_external_unicast_locators);
  return out;
}

void set_intraprocess_delivery(bool on) {
  // Load the default XML profile (if any) first, so that it cannot undo this later.
  dds::DomainParticipantFactory::get_instance()->load_profiles();
  eprosima::fastrtps::LibrarySettingsAttributes settings =
      eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings();
  settings.intraprocess_delivery =
      on ? eprosima::fastrtps::INTRAPROCESS_FULL : eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
}

// ---- QoS ----------------------------------------------------------------------------------------

dds::DomainParticipantQos make_participant_qos(const ParticipantOptions& o) {
  if (o.domain_id < 0 || o.domain_id > kMaxDomainId)
    throw std::invalid_argument("spheres::hil: domain id " + std::to_string(o.domain_id) + " outside 0.." +
                                std::to_string(kMaxDomainId));
  if (o.max_local_participants < 1 || o.max_local_participants > 100)
    throw std::invalid_argument("spheres::hil: max_local_participants must be 1..100");
  if (o.transport != Transport::udp && !o.interface_address.empty())
    throw std::invalid_argument("spheres::hil: interface address \"" + o.interface_address + "\" given with transport " +
                                transport_name(o.transport) + "; an interface needs transport udp");
  if (o.transport != Transport::udp && !o.peers.empty())
    throw std::invalid_argument("spheres::hil: peer \"" + o.peers.front() + "\" given with transport " +
                                transport_name(o.transport) + "; peers need transport udp");
  if (o.interface_address.empty() && !o.peers.empty())
    throw std::invalid_argument("spheres::hil: peer \"" + o.peers.front() +
                                "\" given without an interface address (the wires would stay on 127.0.0.1)");
  // Every address is checked before anything is built: a bad one is refused whatever its place.
  const Ipv4 self = o.interface_address.empty() ? Ipv4{127, 0, 0, 1}
                                                : unicast_ipv4(o.interface_address, "interface address");
  std::vector<Ipv4> peers;
  for (const std::string& text : o.peers) {
    const Ipv4 a = unicast_ipv4(text, "peer");
    if (a != self && std::find(peers.begin(), peers.end(), a) == peers.end()) peers.push_back(a);
  }

  dds::DomainParticipantQos q;  // Fast DDS's defaults, not an XML profile's
  q.name(o.name);
  auto& builtin = q.wire_protocol().builtin;
  builtin.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::SIMPLE;
  builtin.avoid_builtin_multicast = true;
  builtin.metatrafficUnicastLocatorList.clear();
  builtin.metatrafficMulticastLocatorList.clear();
  builtin.initialPeersList.clear();
  q.wire_protocol().default_unicast_locator_list.clear();
  q.wire_protocol().default_multicast_locator_list.clear();

  auto& transport = q.transport();
  transport.use_builtin_transports = false;  // the builtin UDPv4 would use every interface + multicast
  transport.user_transports.clear();
  if (o.transport == Transport::shm) {
    // Shared memory alone. The locator lists stay empty: Fast DDS then uses the SHM transport's
    // own (a discovery port every local participant of the domain opens, and one unicast port
    // per participant), all segments in /dev/shm of this host.
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    shm->maxInitialPeersRange = o.max_local_participants;
    // A port left by a process killed hard is found dead by a health check before it is taken
    // over; its 1 s default made a restarted executive take 2.4 s to start (two ports), longer
    // than the 1 s a rejoin may take. Live ports answer within microseconds.
    shm->healthy_check_timeout_ms(kShmHealthCheckMs);
    transport.user_transports.push_back(shm);
  } else {
    // One interface: 127.0.0.1, or the interface address asked for (never "every interface").
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    const Locator here = udp_locator(self);
    udp->interfaceWhiteList = {locator_ipv4(here)};
    udp->TTL = 0;  // multicast hops only; were a multicast ever sent, it would not leave the host
    udp->maxInitialPeersRange = o.max_local_participants;
    transport.user_transports.push_back(udp);
    // Unicast only, on that interface: with a unicast metatraffic locator given and no multicast
    // one, Fast DDS adds no default (multicast) discovery locator. Port 0: Fast DDS picks the
    // domain's well-known ports; initial peers expand to participant ids
    // 0..max_local_participants-1 of this host's address and of each peer's.
    builtin.metatrafficUnicastLocatorList.push_back(here);
    builtin.initialPeersList.push_back(here);
    for (const Ipv4& a : peers) builtin.initialPeersList.push_back(udp_locator(a));
    q.wire_protocol().default_unicast_locator_list.push_back(here);
  }
  if (o.security.enabled())
    for (auto& [name, value] : security_properties(o.security)) q.properties().properties().emplace_back(name, value);
  // Announce often. A participant that misses another's initial announcements learns of it only
  // from the periodic one, every 3 s by default: a real-time executive restarted 0.5 s after a
  // kill -9 was seen back after 0.07–0.8 s in half the runs and after 3.3–3.9 s in the others
  // (the plant discovered it at its next announcement). Under DDS Security it is worse: a
  // handshake request that reaches a participant before it has discovered the sender is dropped
  // and Fast DDS 2.9 resends it after 0.5 s, then 1, 2, 4 s (hard-coded); a restarted executive
  // was seen back after 3.6 s, one pair never matched in 20 s. Every 250 ms costs a few small
  // packets a second on this machine's wires and makes every participant known within that.
  auto& d = builtin.discovery_config;
  d.initial_announcements.count = 10;
  d.initial_announcements.period = eprosima::fastrtps::Duration_t(0, 50000000);  // 50 ms
  d.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(0, 250000000);  // 250 ms
  return q;
}

dds::DataWriterQos make_writer_qos(const TopicQos& t, Transport transport) {
  dds::DataWriterQos w;  // Fast DDS's defaults, not a profile's
  w.reliability().kind = t.reliability == Reliability::reliable ? dds::RELIABLE_RELIABILITY_QOS
                                                                : dds::BEST_EFFORT_RELIABILITY_QOS;
  w.history().kind = t.history == History::keep_all ? dds::KEEP_ALL_HISTORY_QOS : dds::KEEP_LAST_HISTORY_QOS;
  w.history().depth = t.depth;
  w.resource_limits().max_instances = 1;
  w.resource_limits().max_samples = t.depth;
  w.resource_limits().max_samples_per_instance = t.depth;
  w.resource_limits().allocated_samples = t.depth;
  w.durability().kind = t.durability == Durability::transient_local ? dds::TRANSIENT_LOCAL_DURABILITY_QOS
                                                                    : dds::VOLATILE_DURABILITY_QOS;
  if (t.liveliness_lease_ms > 0) {
    w.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    w.liveliness().lease_duration = millis(t.liveliness_lease_ms);
    w.liveliness().announcement_period = millis(t.liveliness_lease_ms / 2);
  }
  w.reliable_writer_qos().times.heartbeatPeriod = millis(t.heartbeat_period_ms);
  w.endpoint().history_memory_policy = rtps::PREALLOCATED_MEMORY_MODE;  // every type is fixed-size
  w.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
  if (transport == Transport::udp) w.data_sharing().off();
  else w.data_sharing().automatic();
  return w;
}

dds::DataReaderQos make_reader_qos(const TopicQos& t, Transport transport) {
  dds::DataReaderQos r;
  r.reliability().kind = t.reliability == Reliability::reliable ? dds::RELIABLE_RELIABILITY_QOS
                                                                : dds::BEST_EFFORT_RELIABILITY_QOS;
  r.history().kind = t.history == History::keep_all ? dds::KEEP_ALL_HISTORY_QOS : dds::KEEP_LAST_HISTORY_QOS;
  r.history().depth = t.depth;
  r.resource_limits().max_instances = 1;
  r.resource_limits().max_samples = t.depth;
  r.resource_limits().max_samples_per_instance = t.depth;
  r.resource_limits().allocated_samples = t.depth;
  r.durability().kind = t.durability == Durability::transient_local ? dds::TRANSIENT_LOCAL_DURABILITY_QOS
                                                                    : dds::VOLATILE_DURABILITY_QOS;
  if (t.liveliness_lease_ms > 0) {
    r.liveliness().kind = dds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    r.liveliness().lease_duration = millis(t.liveliness_lease_ms);
    r.liveliness().announcement_period = millis(t.liveliness_lease_ms / 2);
  }
  r.endpoint().history_memory_policy = rtps::PREALLOCATED_MEMORY_MODE;
  if (transport == Transport::udp) r.data_sharing().off();
  else r.data_sharing().automatic();
  return r;
}

// ---- Participant --------------------------------------------------------------------------------

class Participant::Listener final : public dds::DomainParticipantListener {
 public:
  void on_participant_discovery(dds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    using S = rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    std::ostringstream g;
    g << info.info.m_guid;
    const std::string guid = g.str();
    std::lock_guard<std::mutex> lock(mutex_);
    Peer* peer = nullptr;
    for (Peer& p : peers_)
      if (p.guid == guid) peer = &p;
    if (info.status == S::DISCOVERED_PARTICIPANT || info.status == S::CHANGED_QOS_PARTICIPANT) {
      if (!peer) {
        peers_.emplace_back();
        peer = &peers_.back();
        peer->guid = guid;
      }
      peer->name = info.info.m_participantName.to_string();
      peer->alive = true;
      peer->locators.clear();
      append(peer->locators, info.info.metatraffic_locators.unicast);
      append(peer->locators, info.info.metatraffic_locators.multicast);
      append(peer->locators, info.info.default_locators.unicast);
      append(peer->locators, info.info.default_locators.multicast);
    } else if (peer) {  // removed, dropped, ignored
      peer->alive = false;
    }
    changed_.notify_all();
  }

  std::vector<Peer> peers() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return peers_;
  }

  bool wait_peers(std::size_t n, std::chrono::milliseconds timeout) const {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] {
      std::size_t alive = 0;
      for (const Peer& p : peers_) alive += p.alive ? 1U : 0U;
      return alive >= n;
    });
  }

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::vector<Peer> peers_;
};

Participant::Participant(const ParticipantOptions& options) : options_(options) {
  for (const char* var : {"ROS_DISCOVERY_SERVER", "FASTDDS_ENVIRONMENT_FILE"}) {
    const char* v = std::getenv(var);
    if (v && *v)
      throw std::runtime_error(std::string("spheres::hil: ") + var +
                               " is set; it would make Fast DDS a discovery client of another host. Unset it.");
  }
  qos_ = make_participant_qos(options_);
  if (!options_.interface_address.empty()) require_running_interface(options_.interface_address);
  if (options_.transport == Transport::shm) {
    // Shared memory: take the first participant id whose unicast ports (RTPS port mapping:
    // 7400 + 250 domain + 10 + 2 id, and + 1) have no segment in /dev/shm. Fast DDS's own choice
    // takes over the port of a process killed hard, and the peers that still map that dead
    // segment do not hear the newcomer for about a second; a fresh port lets a restarted node
    // rejoin at once. Discovery over SHM does not depend on the id.
    // Processes starting at the same instant must not pick the same id: each holds an flock on
    // /tmp/spheres_hil_d<domain>_id<id>.lock while its participant lives (the kernel drops it when
    // the process dies, however it dies).
    for (std::uint32_t id = 0; id < options_.max_local_participants; ++id) {
      const int meta = 7400 + 250 * options_.domain_id + 10 + 2 * static_cast<int>(id);
      const auto taken = [](int port) {
        return access(("/dev/shm/fastrtps_port" + std::to_string(port)).c_str(), F_OK) == 0;
      };
      const std::string lock = "/tmp/spheres_hil_d" + std::to_string(options_.domain_id) + "_id" + std::to_string(id) + ".lock";
      const int fd = open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
      if (fd < 0) continue;
      if (flock(fd, LOCK_EX | LOCK_NB) != 0 || taken(meta) || taken(meta + 1)) {
        close(fd);
        continue;
      }
      id_lock_fd_ = fd;
      qos_.wire_protocol().participant_id = static_cast<std::int32_t>(id);
      break;
    }
  }
  listener_ = std::make_unique<Listener>();
  std::string failure;
  at_normal_priority([&] {
    auto* factory = dds::DomainParticipantFactory::get_instance();
    participant_ = factory->create_participant(static_cast<dds::DomainId_t>(options_.domain_id), qos_,
                                               listener_.get(), dds::StatusMask::none());
    if (!participant_) {
      failure = "cannot create the DDS participant";
      return;
    }
    register_types(participant_);
    publisher_ = participant_->create_publisher(dds::PublisherQos(), nullptr, dds::StatusMask::none());
    subscriber_ = participant_->create_subscriber(dds::SubscriberQos(), nullptr, dds::StatusMask::none());
    if (!publisher_ || !subscriber_) failure = "cannot create the DDS publisher and subscriber";
  });
  if (!failure.empty()) {
    release();  // a throwing constructor runs no destructor: free what exists
    if (id_lock_fd_ >= 0) close(id_lock_fd_);
    std::string where = "domain " + std::to_string(options_.domain_id) + ", " + transport_name(options_.transport);
    if (!options_.interface_address.empty()) where += ", interface " + options_.interface_address;
    throw std::runtime_error("spheres::hil: " + failure + " (" + where + ")");
  }
}

Participant::~Participant() {
  release();
  if (id_lock_fd_ >= 0) close(id_lock_fd_);  // after the participant (and its ports) are gone
}

void Participant::release() {
  if (!participant_) return;
  if (endpoints_.load() != 0)
    std::fprintf(stderr, "spheres::hil: participant deleted with %d writers/readers still alive\n",
                 endpoints_.load());
  participant_->delete_contained_entities();  // any writer/reader left, publisher, subscriber, topics
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  participant_ = nullptr;
  publisher_ = nullptr;
  subscriber_ = nullptr;
  topics_.clear();
}

std::vector<Participant::Peer> Participant::peers() const { return listener_->peers(); }

bool Participant::wait_peers(std::size_t n, std::chrono::milliseconds timeout) const {
  return listener_->wait_peers(n, timeout);
}

dds::Topic* Participant::topic(Stream s, int node) {
  const std::string name = topic_name(s, node);
  std::lock_guard<std::mutex> lock(topics_mutex_);
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  dds::Topic* t = participant_->create_topic(name, stream_type_name(s), dds::TopicQos());
  if (!t) throw std::runtime_error("spheres::hil: cannot create topic " + name);
  topics_.emplace(name, t);
  return t;
}

namespace {
// Fast DDS logs why it refused an endpoint; with security the likely cause is the identity's
// permissions, which the error then names.
std::string refused_why(const Participant& p) {
  const auto& sec = p.options().security;
  return sec.enabled() ? " (identity \"" + sec.identity + "\" of " + sec.dir + ": not granted by its permissions?)" : "";
}
}  // namespace

// ---- writers ------------------------------------------------------------------------------------

WriterBase::WriterBase(Participant& participant, Stream s, int node, const TopicQos& qos)
    : participant_(participant), topic_name_(hil::topic_name(s, node)) {
  dds::Topic* topic = participant.topic(s, node);
  const dds::DataWriterQos wq = make_writer_qos(qos, participant.transport());
  at_normal_priority([&] {
    writer_ = participant.publisher()->create_datawriter(topic, wq, nullptr, dds::StatusMask::none());
  });
  if (!writer_) throw std::runtime_error("spheres::hil: cannot create a writer on " + topic_name_ + refused_why(participant));
  ++participant_.endpoints_;
}

WriterBase::~WriterBase() {
  if (!writer_) return;
  participant_.publisher()->delete_datawriter(writer_);
  writer_ = nullptr;
  --participant_.endpoints_;
}

bool WriterBase::write_raw(void* sample) { return writer_->write(sample); }

int WriterBase::matched() const {
  dds::PublicationMatchedStatus st;
  writer_->get_publication_matched_status(st);
  return st.current_count;
}

bool WriterBase::wait_matched(int n, std::chrono::milliseconds timeout) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (matched() < n) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

bool WriterBase::wait_acknowledged(std::chrono::milliseconds timeout) {
  return writer_->wait_for_acknowledgments(millis(static_cast<std::int32_t>(timeout.count()))) ==
         ReturnCode::RETCODE_OK;
}

bool WriterBase::assert_liveliness() { return writer_->assert_liveliness() == ReturnCode::RETCODE_OK; }

std::vector<Locator> WriterBase::sending_locators() const {
  eprosima::fastdds::rtps::LocatorList list;
  std::vector<Locator> out;
  if (writer_->get_sending_locators(list) == ReturnCode::RETCODE_OK) append(out, list);
  return out;
}

// ---- readers ------------------------------------------------------------------------------------

class ReaderBase::Listener final : public dds::DataReaderListener {
 public:
  explicit Listener(ReaderBase& owner) : owner_(owner) {}
  void on_data_available(dds::DataReader* reader) override {
    dds::SampleInfo info;
    while (reader->take_next_sample(owner_.scratch_, &info) == ReturnCode::RETCODE_OK)
      if (info.valid_data) owner_.deliver(owner_.scratch_);
  }

 private:
  ReaderBase& owner_;
};

ReaderBase::ReaderBase(Participant& participant, Stream s, int node, const TopicQos& qos)
    : participant_(participant), stream_(s), node_(node), qos_(qos), topic_name_(hil::topic_name(s, node)) {}

void ReaderBase::open(bool listen, void* scratch) {
  scratch_ = scratch;
  dds::Topic* topic = participant_.topic(stream_, node_);
  const dds::DataReaderQos rq = make_reader_qos(qos_, participant_.transport());
  if (listen) listener_ = std::make_unique<Listener>(*this);
  at_normal_priority([&] {
    reader_ = participant_.subscriber()->create_datareader(
        topic, rq, listener_.get(), listen ? dds::StatusMask::data_available() : dds::StatusMask::none());
  });
  if (!reader_) throw std::runtime_error("spheres::hil: cannot create a reader on " + topic_name_ + refused_why(participant_));
  ++participant_.endpoints_;
}

void ReaderBase::close() {
  if (!reader_) return;
  reader_->set_listener(nullptr);
  participant_.subscriber()->delete_datareader(reader_);  // returns after a running callback ended
  reader_ = nullptr;
  --participant_.endpoints_;
}

ReaderBase::~ReaderBase() { close(); }

bool ReaderBase::take_raw(void* out) {
  dds::SampleInfo info;
  while (reader_->take_next_sample(out, &info) == ReturnCode::RETCODE_OK)
    if (info.valid_data) return true;
  return false;
}

int ReaderBase::matched() const {
  dds::SubscriptionMatchedStatus st;
  reader_->get_subscription_matched_status(st);
  return st.current_count;
}

bool ReaderBase::wait_matched(int n, std::chrono::milliseconds timeout) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (matched() < n) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

int ReaderBase::alive_writers() const {
  dds::LivelinessChangedStatus st;
  reader_->get_liveliness_changed_status(st);
  return st.alive_count;
}

int ReaderBase::not_alive_writers() const {
  dds::LivelinessChangedStatus st;
  reader_->get_liveliness_changed_status(st);
  return st.not_alive_count;
}

int ReaderBase::lost() const {
  dds::SampleLostStatus st;
  reader_->get_sample_lost_status(st);
  return st.total_count;
}

}  // namespace spheres::hil
