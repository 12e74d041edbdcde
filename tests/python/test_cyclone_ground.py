"""A second DDS vendor on the HIL's wire: apps/python/ground.py, built on Eclipse Cyclone DDS,
joins a real-time session of `sphere_hil run --external-ground` (sphere_plant and sphere_exec on
Fast DDS 2.9) over UDP on 127.0.0.1,
reads sphere 1's status and telemetry, and powers the sphere on and enables it; the sphere obeys
(idle, then station keeping where it is, 4.2.4 rule 1), and a second ground station that joins the
run under way aborts it. sphere_hil is started here and stopped by
its PID; nothing is left in /dev/shm.
"""
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "apps" / "python"))
import ground  # noqa: E402

TABLE = ROOT / "config" / "tests" / "example1_waypoints.yaml"
DOMAIN = 171  # no other test uses it


def shm_entries():
    return set(os.listdir("/dev/shm"))


@pytest.fixture
def session(tmp_path):
    """`sphere_hil run --realtime --external-ground` over UDP: sphere_plant and sphere_exec for
    sphere 1, no scripted ground; stopped by its PID (it stops its children by theirs)."""
    before = shm_entries()
    hil = subprocess.Popen([os.environ["SPHERE_HIL"], "run", str(TABLE), "--realtime", "--external-ground",
                            "--transport", "udp", "--domain", str(DOMAIN), "--quiet", "--out", str(tmp_path / "out")],
                           stdout=open(tmp_path / "hil.out", "w"), stderr=open(tmp_path / "hil.err", "w"))
    try:
        yield tmp_path
    finally:
        if hil.poll() is None:
            hil.send_signal(signal.SIGTERM)
        try:
            status = hil.wait(timeout=30)
        except subprocess.TimeoutExpired:
            hil.kill()
            hil.wait()
            raise
        assert status == 128 + signal.SIGTERM, (tmp_path / "hil.err").read_text()
        assert "every child stopped" in (tmp_path / "hil.err").read_text()
    assert shm_entries() - before == set(), "left in /dev/shm"


def wait_for(what, seconds):
    until = time.monotonic() + seconds
    while time.monotonic() < until:
        value = what()
        if value:
            return value
        time.sleep(0.05)
    return None


def test_cyclone_ground_station_reads_the_session_and_commands_a_sphere(session):
    g = ground.GroundStation(DOMAIN)
    assert g.join(timeout_s=30.0), "the plant did not start the run with the Cyclone ground: " + \
        (session / "hil.err").read_text()
    phases = []

    def phase_now():
        for st in g.status(1):
            assert st.sphere == 1
            phases.append(st.phase)
        return phases[-1] if phases else None

    # Status (Fast DDS writer, transient-local) read by Cyclone: the sphere is off until told.
    assert wait_for(lambda: phase_now() is not None, 10.0) is not None
    assert phases[-1] == 0  # off
    time.sleep(0.5)  # the plant's own match of this writer settles (a volatile reader)
    g.send(1, "power_on")
    assert wait_for(lambda: phase_now() == 1, 10.0), f"phases seen: {phases}"  # idle
    g.send(1, "enable")
    assert wait_for(lambda: phase_now() == 2, 10.0), f"phases seen: {phases}"  # station keeping

    # Telemetry records over Cyclone: station keeping, at the sphere's true position (the table's
    # true_initial_state; PADS has a fix by now).
    truth = yaml.safe_load(TABLE.read_text())["spheres"][0]["true_initial_state"]["position"]
    records = []

    def station_keeping_rows():
        records.extend(g.telemetry(1))
        return [r for r in records if r.phase == 2]

    rows = wait_for(lambda: len(station_keeping_rows()) >= 5 and station_keeping_rows(), 15.0)
    assert rows, f"{len(records)} records, phases {[r.phase for r in records][:20]}"
    for r in rows:
        assert r.sphere == 1
        assert r.flags & 1  # kFlagControlEnabled
    last = rows[-1]
    assert sum((a - b) ** 2 for a, b in zip(last.estimate[:3], truth)) ** 0.5 < 0.1
    assert [r.onboard_ms for r in rows] == sorted(r.onboard_ms for r in rows)

    # A second ground station, the command-line one in a process of its own, joins the run under
    # way (its radio counts from 1 again: a new incarnation of the ground) and aborts.
    cli = subprocess.run([sys.executable, str(ROOT / "apps" / "python" / "ground.py"), "--domain", str(DOMAIN),
                          "send", "1", "abort"], capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0, cli.stderr
    assert wait_for(lambda: phase_now() == 1, 10.0), f"phases seen: {phases}"  # idle: control off
    g.leave()


def test_ground_payload_is_the_radio_protocols_ground_message():
    # Independent of the C++ encoder: [32][stamp i32 LE][command][test] (radio_protocol.hpp).
    assert ground.ground_payload("begin_test", 3, 258) == bytes([32, 2, 1, 0, 0, 2, 3])
    assert ground.ground_payload("power_on") == bytes([32, 0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError):
        ground.ground_payload("begin_test")
    with pytest.raises(ValueError):
        ground.ground_payload("abort", 2)
    with pytest.raises(ValueError):
        ground.ground_payload("launch")
    config = ground.cyclone_config()
    assert "127.0.0.1" in config and "<AllowMulticast>false</AllowMulticast>" in config
