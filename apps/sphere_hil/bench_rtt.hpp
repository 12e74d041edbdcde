// sphere_hil bench rtt: the round-trip time of the HIL wires, with and without DDS Security
// (the cost of security on round-trip latency).
//   sphere_hil bench rtt [--trips N] [--domain D] [--transport shm|udp] [--secure [--security-dir DIR]] [--json]
// Two participants in this process, intraprocess delivery off (every sample crosses the
// transport, as between processes): one with the identity of sphere 1 writes its Report, the
// other, the plant's, answers each with a Grant from its reader's callback; one trip in flight.
// Also the time from creating the participants to both pairs matched (with security: the
// handshakes). Prints p50/p99/p99.9/max; --json the same as one object.
#pragma once

#include "node_options.hpp"

namespace spheres::hilnode {

struct RttOptions {
  int trips = 10000;
  bool json = false;
  WireOptions wires;
};

/// Runs the bench; returns the exit code (0, or 1 when a trip got no answer within 1 s).
int bench_rtt(const RttOptions& options);

}  // namespace spheres::hilnode
