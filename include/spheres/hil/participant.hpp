// Fast DDS 2.9 entities for the HIL wires (docs/DESIGN.md §7): a participant that keeps all traffic on
// this host, and typed writers and readers of the streams of convert.hpp.
//
// Host only by default: builtin transports off; transport shm = the shared-memory transport
// alone (its discovery port is a shared-memory segment, not a network address), transport udp =
// UDPv4 bound to 127.0.0.1 with metatraffic and user traffic on 127.0.0.1 unicast, initial peers
// the participant ports of 127.0.0.1, no multicast locator, multicast TTL 0, and data sharing off
// (udp is what separate hosts use: nothing goes through shared memory). A Participant refuses to
// start when ROS_DISCOVERY_SERVER or FASTDDS_ENVIRONMENT_FILE is set, since either would turn
// Fast DDS's discovery into a client of some other server.
//
// Multi-host (udp only, on request): ParticipantOptions::interface_address replaces 127.0.0.1 as
// the one whitelisted interface and the unicast locators, and ParticipantOptions::peers names the
// other hosts; initial peers are then the participant ports of each peer and of this host's own
// address. Still unicast only, no multicast locator, TTL 0.
//
// Threads: Fast DDS's threads inherit the scheduling policy of the thread that creates the
// participant, a reader (data sharing starts a thread per reader) or a writer; SCHED_FIFO DDS
// threads made latency worse here (MACHINE.md). Every constructor below therefore creates its
// DDS entity from a thread at SCHED_OTHER: the caller's own thread when it already is, else a
// short-lived helper thread that drops to SCHED_OTHER first.
//
// Lifetime: no DDS entity lives in a static. Writers and readers delete their DDS entity in their
// destructor and must be destroyed before their Participant (declare the Participant first);
// the Participant deletes whatever is left, then itself.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/rtps/common/Locator.h>

#include "spheres/hil/convert.hpp"
#include "spheres/hil/security.hpp"

namespace eprosima::fastdds::dds {
class DataReader;
class DataWriter;
class Publisher;
class Subscriber;
class Topic;
}  // namespace eprosima::fastdds::dds

namespace spheres::hil {

namespace dds = eprosima::fastdds::dds;
using Locator = eprosima::fastrtps::rtps::Locator_t;

enum class Transport : std::uint8_t { shm, udp };
const char* transport_name(Transport t);                 ///< "shm", "udp"
bool parse_transport(std::string_view text, Transport& out);  ///< false for anything else

/// Fast DDS maps domain d to UDP ports 7400 + 250 d + ...: 0..232 fit in 16 bits.
constexpr int kMaxDomainId = 232;

/// Health check of an existing shared-memory port before it is reused [ms] (participant.cpp).
constexpr std::uint32_t kShmHealthCheckMs = 100;

struct ParticipantOptions {
  int domain_id = 0;
  Transport transport = Transport::shm;
  std::string name = "spheres";
  /// Initial peers: the discovery ports of participant ids 0..n-1 on this host (a plant, three
  /// executives, the panel, the recorder, with room to spare; each participant of a domain on
  /// this host takes the next free id).
  std::uint32_t max_local_participants = 16;
  /// Multi-host use, udp only. The IPv4 address (a.b.c.d) of this host's interface that carries
  /// the wires instead of 127.0.0.1: the transport's only whitelisted interface and the address of
  /// its unicast metatraffic and user locators. Empty: 127.0.0.1 (nothing leaves this host).
  std::string interface_address;
  /// Multi-host use, needs interface_address: IPv4 addresses of the other hosts. Initial peers are
  /// participant ids 0..max_local_participants-1 of each peer and of interface_address itself.
  std::vector<std::string> peers;
  /// DDS Security (security.hpp): off unless security.dir is set.
  SecurityOptions security;
};

/// The participant QoS for `options` (pure; exposed so that tests can inspect every locator).
/// Throws std::invalid_argument for a domain id outside 0..kMaxDomainId, and, naming the bad value,
/// for an interface address or peers with Transport::shm, peers without an interface address, or
/// an address that is not a unicast IPv4 address a.b.c.d (malformed, 0.0.0.0, multicast,
/// 240.0.0.0 and above); with security, for a missing or unprotected file of the set.
dds::DomainParticipantQos make_participant_qos(const ParticipantOptions& options);
/// The writer and reader QoS of a topic of `qos` on `transport` (data sharing off for udp).
dds::DataWriterQos make_writer_qos(const TopicQos& qos, Transport transport);
dds::DataReaderQos make_reader_qos(const TopicQos& qos, Transport transport);

/// Every locator a participant QoS names: metatraffic unicast/multicast, initial peers, default
/// unicast/multicast, and the external locators.
std::vector<Locator> qos_locators(const dds::DomainParticipantQos& qos);
/// A shared-memory locator, or UDPv4 127.0.0.1 (any port). Everything else (another address,
/// any multicast, UDPv6, TCP) is not host-local.
bool is_host_local(const Locator& locator);
/// The dotted IPv4 address of a UDPv4/TCPv4 locator ("10.213.7.1"); "" for other kinds.
std::string locator_ipv4(const Locator& locator);
bool is_multicast(const Locator& locator);  ///< an IPv4/IPv6 multicast address
std::string locator_string(const Locator& locator);

/// Same-process delivery that bypasses the transports (Fast DDS's default: on). Process-wide;
/// set it before creating participants. Tests turn it off to exercise the transports.
void set_intraprocess_delivery(bool on);

/// A participant on one domain, configured for this host only unless given an interface and peers
/// (see the file comment).
class Participant {
 public:
  /// Throws std::runtime_error when Fast DDS refuses, or when options.interface_address is not
  /// an address of an interface of this host that is up and running (Fast DDS 2.9 would then
  /// quietly bind to none); std::invalid_argument for bad options.
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  const ParticipantOptions& options() const { return options_; }
  Transport transport() const { return options_.transport; }
  const dds::DomainParticipantQos& qos() const { return qos_; }

  /// Another participant of the domain, as it announced itself.
  struct Peer {
    std::string name;
    std::string guid;
    std::vector<Locator> locators;  ///< its metatraffic and default locators, unicast and multicast
    bool alive = true;              ///< false once removed or dropped
  };
  std::vector<Peer> peers() const;
  /// Waits until `n` peers are alive; false on timeout.
  bool wait_peers(std::size_t n, std::chrono::milliseconds timeout) const;

  // For the writers and readers (and for code that needs raw Fast DDS).
  dds::DomainParticipant* dds_participant() const { return participant_; }
  dds::Publisher* publisher() const { return publisher_; }
  dds::Subscriber* subscriber() const { return subscriber_; }
  /// The topic of (stream, node), created on first use. Throws std::invalid_argument when the
  /// node has no such stream.
  dds::Topic* topic(Stream s, int node);

 private:
  friend class WriterBase;
  friend class ReaderBase;
  class Listener;
  void release();  ///< deletes every DDS entity of this participant, then the participant

  ParticipantOptions options_;
  dds::DomainParticipantQos qos_;
  std::unique_ptr<Listener> listener_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
  std::mutex topics_mutex_;
  std::map<std::string, dds::Topic*> topics_;
  std::atomic<int> endpoints_{0};  ///< live Writer/Reader objects (must be 0 at destruction)
  int id_lock_fd_ = -1;            ///< shm: the flock on this participant's id (participant.cpp)
};

/// Untyped part of a writer (participant.cpp).
class WriterBase {
 public:
  WriterBase(const WriterBase&) = delete;
  WriterBase& operator=(const WriterBase&) = delete;

  int matched() const;  ///< readers currently matched
  bool wait_matched(int n, std::chrono::milliseconds timeout) const;
  /// Blocks until every matched reader acknowledged every sample written; false on timeout.
  /// Over shm a data-sharing reader acknowledges a sample when it takes it, and Fast DDS 2.9
  /// never repeats an acknowledgement its SHM port queue dropped (it ignores the writer's
  /// heartbeats for data-sharing writers): there this may time out although everything arrived.
  /// Flow control belongs in the application (the lockstep's grant/report), not here.
  bool wait_acknowledged(std::chrono::milliseconds timeout);
  /// MANUAL_BY_TOPIC liveliness without writing a sample.
  bool assert_liveliness();
  /// Locators this writer may send from (Fast DDS's get_sending_locators).
  std::vector<Locator> sending_locators() const;
  const std::string& topic_name() const { return topic_name_; }
  dds::DataWriter* dds_writer() const { return writer_; }

 protected:
  WriterBase(Participant& participant, Stream s, int node, const TopicQos& qos);
  ~WriterBase();
  bool write_raw(void* sample);

 private:
  Participant& participant_;
  std::string topic_name_;
  dds::DataWriter* writer_ = nullptr;
};

/// A writer of stream S of one node. write() serializes and sends the sample synchronously; with
/// keep_last it never waits for readers (a full history drops its oldest sample, acknowledged or
/// not: flow control is the application's).
template <Stream S>
class Writer final : public WriterBase {
 public:
  using Type = StreamType_t<S>;
  Writer(Participant& participant, int node, const TopicQos& qos = default_qos(S))
      : WriterBase(participant, S, node, qos) {}
  bool write(const Type& sample) { return write_raw(const_cast<Type*>(&sample)); }
};

/// Untyped part of a reader (participant.cpp).
class ReaderBase {
 public:
  ReaderBase(const ReaderBase&) = delete;
  ReaderBase& operator=(const ReaderBase&) = delete;

  int matched() const;  ///< writers currently matched
  bool wait_matched(int n, std::chrono::milliseconds timeout) const;
  /// Liveliness of the matched writers (Fast DDS's liveliness-changed status).
  int alive_writers() const;
  int not_alive_writers() const;
  /// Samples Fast DDS reports lost to this reader (its sample-lost status, e.g. a data-sharing
  /// writer overwrote them first). Not exhaustive: the seq numbers are the definitive check.
  int lost() const;
  const std::string& topic_name() const { return topic_name_; }
  dds::DataReader* dds_reader() const { return reader_; }

 protected:
  ReaderBase(Participant& participant, Stream s, int node, const TopicQos& qos);
  ~ReaderBase();
  /// Creates the DDS reader; with `listen`, samples go to deliver() on a DDS thread. Called by the
  /// typed reader once its scratch sample and handler exist.
  void open(bool listen, void* scratch);
  /// Deletes the DDS reader (waits for a running callback); idempotent.
  void close();
  bool take_raw(void* out);
  virtual void deliver(const void* sample) = 0;

 private:
  class Listener;
  Participant& participant_;
  Stream stream_;
  int node_;
  TopicQos qos_;
  std::string topic_name_;
  std::unique_ptr<Listener> listener_;
  void* scratch_ = nullptr;
  dds::DataReader* reader_ = nullptr;
};

/// A reader of stream S of one node: polling with take_one()/take() into the caller's samples, or
/// a handler that runs on a Fast DDS thread for every sample, taken into a sample the reader owns
/// (this code allocates nothing per sample). The handler must be quick and must not block.
template <Stream S>
class Reader final : public ReaderBase {
 public:
  using Type = StreamType_t<S>;
  using Handler = std::function<void(const Type&)>;

  /// Polling reader.
  Reader(Participant& participant, int node, const TopicQos& qos = default_qos(S))
      : ReaderBase(participant, S, node, qos) {
    open(false, &scratch_);
  }
  /// Listening reader: `handler` gets every sample, in order, on a DDS thread.
  Reader(Participant& participant, int node, Handler handler, const TopicQos& qos = default_qos(S))
      : ReaderBase(participant, S, node, qos), handler_(std::move(handler)) {
    open(true, &scratch_);
  }
  ~Reader() { close(); }

  /// Takes the oldest sample into `out`; false when there is none.
  bool take_one(Type& out) { return take_raw(&out); }
  /// Takes up to `capacity` samples, oldest first, into `out[0..n)`; returns n.
  std::size_t take(Type* out, std::size_t capacity) {
    std::size_t n = 0;
    while (n < capacity && take_raw(&out[n])) ++n;
    return n;
  }

 private:
  void deliver(const void* sample) override {
    if (handler_) handler_(*static_cast<const Type*>(sample));
  }
  Type scratch_{};
  Handler handler_;
};

}  // namespace spheres::hil
