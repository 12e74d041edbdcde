#!/usr/bin/env python3
"""A minimal ground station for a HIL session, on Eclipse Cyclone DDS instead of Fast DDS.

The HIL's topics are plain RTPS: any DDS implementation that speaks it can join a session. This
one uses Cyclone DDS (`cyclonedds` from PyPI, pinned in apps/python/requirements.txt) and needs
nothing of this project's C++ code: the wire types are declared here from
src/plant/hil/spheres_hil.idl (the same names, `spheres::hil::wire::*`, final and unkeyed, plain
CDR as Fast DDS 2.9 writes it), the topics are `spheres/s<N>/<stream>` and
`spheres/ground/<stream>`, and a ground command is a radio packet on `spheres/ground/radio_tx`
whose payload is the radio protocol's Ground message (src/executive/radio_protocol.hpp):

    [0] 32 (Ground)  [1..4] sender's testbed time, ms, int32 little endian  [5] command  [6] test

with the commands of the control panel (Hilstad 2002, 5.2.5) numbered as sci::GroundCommandType:
power_on 0, enable 1, begin_test 2, abort 3, power_off 4.

The session must run over UDP (`--transport udp`, the HIL's loopback default address 127.0.0.1):
Cyclone cannot join Fast DDS's shared-memory transport. Cyclone is configured for 127.0.0.1 only,
multicast off, discovery by unicast to the well-known ports of the participants on this host.

    ground.py --domain 7 watch 1            # print sphere 1's status lines
    ground.py --domain 7 send 1 power_on    # then enable, begin_test 1, abort, power_off
"""
import argparse
import struct
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.core import Qos, Policy
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
import cyclonedds.idl.types as types
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

NO_NEXT_ACTION = 2**63 - 1  # hil::kNoNextAction
PHASES = ["off", "idle", "station_keeping", "test", "nulling_velocity"]
COMMANDS = {"power_on": 0, "enable": 1, "begin_test": 2, "abort": 3, "power_off": 4}
GROUND_MESSAGE = 32  # exec::MsgType::Ground
STL = 1  # hal::Channel::STL, sphere <-> laptop


@final
@dataclass
class RadioPacket(IdlStruct, typename="spheres::hil::wire::RadioPacket"):
    sphere: types.uint8 = 0
    seq: types.uint32 = 0
    stamp_ms: types.int64 = 0
    wall_ns: types.int64 = 0
    channel: types.uint8 = 0
    sender: types.uint8 = field(default=0, metadata={"name": "from"})
    to_mask: types.uint8 = 0
    length: types.uint16 = 0
    sent_us: types.int64 = 0
    payload: types.array[types.uint8, 64] = field(default_factory=lambda: [0] * 64)


@final
@dataclass
class Heartbeat(IdlStruct, typename="spheres::hil::wire::Heartbeat"):
    sphere: types.uint8 = 0
    seq: types.uint32 = 0
    onboard_ms: types.int64 = 0


@final
@dataclass
class Grant(IdlStruct, typename="spheres::hil::wire::Grant"):
    sphere: types.uint8 = 0
    seq: types.uint32 = 0
    grant_until_ms: types.int64 = 0
    imu_seq: types.uint32 = 0
    ir_seq: types.uint32 = 0
    tof_seq: types.uint32 = 0
    radio_seq: types.uint32 = 0
    end_of_run: bool = False
    epoch_ns: types.int64 = 0
    wall_ns: types.int64 = 0


@final
@dataclass
class Report(IdlStruct, typename="spheres::hil::wire::Report"):
    sphere: types.uint8 = 0
    seq: types.uint32 = 0
    reached_ms: types.int64 = 0
    next_ms: types.int64 = 0
    wake_until_ms: types.int64 = 0
    valve_seq: types.uint32 = 0
    ir_flash_seq: types.uint32 = 0
    radio_seq: types.uint32 = 0
    telemetry_seq: types.uint32 = 0
    done: bool = False
    last: bool = False


@final
@dataclass
class Status(IdlStruct, typename="spheres::hil::wire::Status"):
    sphere: types.uint8 = 0
    seq: types.uint32 = 0
    onboard_ms: types.int64 = 0
    phase: types.uint8 = 0
    test: types.uint8 = 0
    maneuver: types.uint8 = 0
    flags: types.uint32 = 0
    position_error: types.float64 = 0.0
    propellant_fraction: types.float64 = 0.0
    battery_fraction: types.float64 = 0.0
    tests_completed: types.int32 = 0
    done: bool = False
    alive_mask: types.uint8 = 0


@final
@dataclass
class Telemetry(IdlStruct, typename="spheres::hil::wire::Telemetry"):
    sphere: types.uint8 = 0
    seq: types.uint32 = 0
    opens_test: bool = False
    time: types.float64 = 0.0
    command_ms: types.int64 = 0
    onboard_ms: types.int64 = 0
    test_time: types.float64 = 0.0
    maneuver_time: types.float64 = 0.0
    test: types.uint8 = 0
    maneuver: types.uint8 = 0
    phase: types.uint8 = 0
    flags: types.uint32 = 0
    estimate: types.array[types.float64, 13] = field(default_factory=lambda: [0.0] * 13)
    target: types.array[types.float64, 13] = field(default_factory=lambda: [0.0] * 13)
    error: types.array[types.float64, 13] = field(default_factory=lambda: [0.0] * 13)
    control: types.array[types.float64, 6] = field(default_factory=lambda: [0.0] * 6)
    on_ms: types.array[types.int16, 12] = field(default_factory=lambda: [0] * 12)
    overruns: types.array[types.uint32, 4] = field(default_factory=lambda: [0] * 4)
    skipped: types.array[types.uint32, 4] = field(default_factory=lambda: [0] * 4)
    reacquisitions: types.uint32 = 0
    has_truth: bool = False
    truth: types.array[types.float64, 13] = field(default_factory=lambda: [0.0] * 13)


def cyclone_config(address: str = "127.0.0.1", max_participants: int = 10) -> str:
    """Cyclone's configuration for one host: the loopback interface, no multicast, unicast
    discovery of participant indexes 0..max_participants-1 at `address` (the RTPS port mapping
    Fast DDS uses too)."""
    return f"""<CycloneDDS><Domain id="any">
  <General><Interfaces><NetworkInterface address="{address}"/></Interfaces>
    <AllowMulticast>false</AllowMulticast></General>
  <Discovery><ParticipantIndex>auto</ParticipantIndex>
    <MaxAutoParticipantIndex>{max_participants - 1}</MaxAutoParticipantIndex>
    <Peers><Peer address="{address}"/></Peers></Discovery>
</Domain></CycloneDDS>"""


def _qos(depth: int, transient_local: bool = False) -> Qos:
    # The HIL's topics are reliable and keep-last (src/plant/hil/README.md, Topics); data
    # representation plain CDR (XCDR1), as Fast DDS 2.9 writes and reads.
    policies = [Policy.Reliability.Reliable(max_blocking_time=100_000_000), Policy.History.KeepLast(depth),
                Policy.DataRepresentation(use_cdrv0_representation=True)]
    if transient_local:
        policies.append(Policy.Durability.TransientLocal)
    return Qos(*policies)


def ground_payload(command: str, test: int = 0, stamp_ms: int = 0) -> bytes:
    """The radio protocol's Ground message for a panel command."""
    if command not in COMMANDS:
        raise ValueError(f"unknown command {command!r} (one of {', '.join(COMMANDS)})")
    if (command == "begin_test") != (test != 0) or not 0 <= test <= 200:
        raise ValueError("begin_test takes a test number 1..200, the other commands none")
    return struct.pack("<Bi", GROUND_MESSAGE, stamp_ms) + bytes([COMMANDS[command], test])


class GroundStation:
    """Joins a HIL session's DDS domain on 127.0.0.1 as its ground node (the laptop's radio).

    A real-time session starts when every node is there: the plant waits for the ground's
    endpoints (radio both ways, grant, report) and its ready report, then sends a grant that
    carries the run's epoch. join() plays that part; leave() says the ground is done."""

    def __init__(self, domain: int, address: str = "127.0.0.1"):
        self._domain = Domain(domain, cyclone_config(address))
        self.participant = DomainParticipant(domain)
        p = self.participant
        self._radio_tx = DataWriter(p, Topic(p, "spheres/ground/radio_tx", RadioPacket), qos=_qos(64))
        self._report = DataWriter(p, Topic(p, "spheres/ground/report", Report), qos=_qos(8))
        self._radio_rx = DataReader(p, Topic(p, "spheres/ground/radio_rx", RadioPacket), qos=_qos(64))
        self._grant = DataReader(p, Topic(p, "spheres/ground/grant", Grant), qos=_qos(8))
        self._plant_heartbeat = DataReader(p, Topic(p, "spheres/plant/heartbeat", Heartbeat), qos=_qos(1))
        self.plant_ms = -1  # the plant's onboard time in its last heartbeat
        self._radio_seq = 0
        self._report_seq = 0
        self.epoch_ns = 0
        self.end_of_run = False
        self._status: dict[int, DataReader] = {}
        self._telemetry: dict[int, DataReader] = {}

    def matched_plant(self) -> bool:
        """True once the plant's readers of this node's radio and reports have matched."""
        return (len(self._radio_tx.get_matched_subscriptions()) > 0 and
                len(self._report.get_matched_subscriptions()) > 0)

    def _send_report(self, last: bool) -> None:
        self._report_seq += 1
        self._report.write(Report(sphere=0, seq=self._report_seq, next_ms=NO_NEXT_ACTION, radio_seq=self._radio_seq,
                                  done=True, last=last))

    def poll(self) -> None:
        """Takes the plant's grants (start epoch, end of run) and heartbeats received so far."""
        for g in self._grant.take(N=64):
            if g.epoch_ns:
                self.epoch_ns = g.epoch_ns
            self.end_of_run = self.end_of_run or g.end_of_run
        for h in self._plant_heartbeat.take(N=8):
            self.plant_ms = h.onboard_ms

    def join(self, timeout_s: float = 30.0) -> bool:
        """Waits for the plant, reports ready (repeatedly: the first may precede the plant's
        reader) and returns True once the plant has started the run: its start grant, or, for a
        ground that joins a run under way, a plant heartbeat whose time has moved on."""
        until = time.monotonic() + timeout_s
        while time.monotonic() < until:
            if self.matched_plant():
                self._send_report(last=False)
            time.sleep(0.1)
            self.poll()
            if self.epoch_ns or (self.plant_ms > 0 and self.matched_plant()):
                return True
        return False

    def leave(self) -> None:
        """The ground's last report: the plant goes on without it."""
        self._send_report(last=True)

    def status(self, sphere: int) -> list[Status]:
        """Status samples of `sphere` received since the last call (the writer keeps the latest
        for a late reader: transient-local, depth 1)."""
        if sphere not in self._status:
            topic = Topic(self.participant, f"spheres/s{sphere}/status", Status)
            self._status[sphere] = DataReader(self.participant, topic, qos=_qos(1, transient_local=True))
        return list(self._status[sphere].take(N=64))

    def telemetry(self, sphere: int) -> list[Telemetry]:
        """Telemetry records of `sphere` received since the last call."""
        if sphere not in self._telemetry:
            topic = Topic(self.participant, f"spheres/s{sphere}/telemetry", Telemetry)
            self._telemetry[sphere] = DataReader(self.participant, topic, qos=_qos(1024))
        return list(self._telemetry[sphere].take(N=1024))

    def send(self, sphere: int, command: str, test: int = 0, stamp_ms: int = 0) -> None:
        """Sends a panel command to `sphere` (1..3) over STL, through the plant's radio model."""
        if not 1 <= sphere <= 3:
            raise ValueError("sphere must be 1..3")
        payload = ground_payload(command, test, stamp_ms)
        self._radio_seq += 1
        self._radio_tx.write(RadioPacket(sphere=0, seq=self._radio_seq, stamp_ms=stamp_ms, channel=STL, sender=0,
                                         to_mask=1 << sphere, length=len(payload),
                                         payload=list(payload) + [0] * (64 - len(payload))))


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domain", type=int, required=True, help="the session's DDS domain id")
    sub = p.add_subparsers(dest="what", required=True)
    w = sub.add_parser("watch", help="print a sphere's status lines")
    w.add_argument("sphere", type=int)
    w.add_argument("--seconds", type=float, default=10.0)
    s = sub.add_parser("send", help="send one panel command")
    s.add_argument("sphere", type=int)
    s.add_argument("command", choices=list(COMMANDS))
    s.add_argument("test", type=int, nargs="?", default=0)
    a = p.parse_args(argv)
    g = GroundStation(a.domain)
    if not g.join():
        print("ground.py: no sphere_plant started a real-time run on this domain", file=sys.stderr)
        return 1
    if a.what == "send":
        time.sleep(0.5)  # the plant's side of the match settles too (a volatile reader)
        g.send(a.sphere, a.command, a.test)
        time.sleep(0.5)  # reliable delivery before the participant goes
        g.leave()
        return 0
    until = time.monotonic() + a.seconds
    while time.monotonic() < until and not g.end_of_run:
        for st in g.status(a.sphere):
            print(f"sphere {st.sphere}: phase {PHASES[st.phase] if st.phase < len(PHASES) else '?'} test {st.test} "
                  f"maneuver {st.maneuver} err {st.position_error:.3f} m", flush=True)
        g.poll()
        time.sleep(0.1)
    g.leave()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
