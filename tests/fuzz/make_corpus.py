#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/) and the YAML
dictionary (tests/fuzz/yaml.dict). Standard library only; run from anywhere:

    python3 tests/fuzz/make_corpus.py

YAML seeds are copies of shipped files (tables, vehicles, testbeds); the binary seeds are
encoded here from the published layouts, independently of the C++ encoders:
  radio        src/executive/radio_protocol.hpp: [type][stamp i32 LE][body]
  dds_samples  a type selector byte (order of spheres/hil/type_support.hpp), then the RTPS
               encapsulation (00 01 00 00: CDR little-endian) and the CDR body of
               src/plant/hil/spheres_hil.idl (each field aligned to its own size)
  rawlog       a mode byte (tests/fuzz/fuzz_rawlog.cpp), then a spheres-rawlog/1 file
               (src/core/RAWLOG.md)
The files are committed; rerun after changing a layout. The fuzz runs never write here
(cmake/spheres.sh fuzz copies each corpus to build-fuzz/ first).
"""
import json
import pathlib
import re
import shutil
import struct
import zlib

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
CORPUS = HERE / "corpus"


def fresh(name):
    d = CORPUS / name
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    return d


def copy_yaml(target, files):
    d = fresh(target)
    for f in files:
        shutil.copy(ROOT / f, d / pathlib.Path(f).name)


# ---- expressions: the ${...} bodies of the shipped tables, and a few more shapes ----------------
def expressions():
    d = fresh("expression")
    found = set()
    for f in sorted((ROOT / "config").rglob("*.yaml")) + sorted((ROOT / "tests" / "data").glob("*.yaml")):
        found.update(re.findall(r"\$\{([^}]*)\}", f.read_text()))
    extra = ["i * angle", "max(i, 3) - min(angle, -1)", "i > 1 ? sqrt(i) : -i", "2^-i + abs(angle)",
             "sum(1, 2, i)", "avg(i, angle)", "atan2(1, 2)", "1e-3 * i"]
    for k, e in enumerate(sorted(found) + extra):
        (d / f"expr{k:02d}.txt").write_text(e)


# ---- radio packets ------------------------------------------------------------------------------
def radio():
    d = fresh("radio")
    def msg(t, stamp, body=b""):
        return bytes([t]) + struct.pack("<i", stamp) + body
    seeds = {
        "ready": msg(1, 1000, bytes([2])),
        "terminate": msg(2, 2000, bytes([7]) + struct.pack("<i", 2500)),
        "force_terminate_wait": msg(3, 2100, bytes([0]) + struct.pack("<i", -1)),
        "force_next": msg(4, 2200, bytes([3])),
        "state": msg(5, 3000, struct.pack("<13f", 1.0, 1.25, 0.5, 0.01, -0.02, 0.0, 0.0, 0.0, 0.0, 1.0, 0.1, 0.0, -0.05)),
        "next_ir": msg(6, 3100, struct.pack("<i", 3200)),
        "test_done": msg(16, 4000),
        # Ground (32): the command (power_on 0, enable 1, begin_test 2, abort 3, power_off 4), the test
        "power_on": msg(32, 4500, bytes([0, 0])),
        "begin_test": msg(32, 5000, bytes([2, 1])),
        "abort": msg(32, 6000, bytes([3, 0])),
    }
    for name, b in seeds.items():
        (d / f"{name}.bin").write_bytes(b)
    # Longer than a payload: the 2-byte length field form, here with a length past kMaxPayload.
    (d / "length_field.bin").write_bytes(struct.pack("<H", 300) + seeds["state"] + bytes(64 - len(seeds["state"])))


# ---- DDS samples (CDR) --------------------------------------------------------------------------
class Cdr:
    def __init__(self):
        self.b = bytearray()

    def put(self, fmt, *values):
        size = struct.calcsize("<" + fmt.lstrip("0123456789"))
        self.b += bytes(-len(self.b) % size)  # align to the field's own size, from the body start
        self.b += struct.pack("<" + fmt, *values)
        return self


TYPES = ["ImuSample", "IrEvent", "TofFrame", "RadioPacket", "ValveCommand", "IrFlashRequest", "Heartbeat",
         "Status", "Telemetry", "Truth", "Grant", "Report", "Summary"]


def dds_samples():
    d = fresh("dds_samples")
    head = lambda c, sphere, seq, stamp: c.put("B", sphere).put("I", seq).put("q", stamp)
    s = {}
    c = head(Cdr(), 1, 10, 100).put("q", 0).put("q", 100000)
    s["ImuSample"] = c.put("3d", 0.01, -0.02, 9.8e-6).put("3d", 0.001, 0.0, -0.002).put("B", 0)
    s["IrEvent"] = head(Cdr(), 2, 3, 200).put("q", 0).put("q", 200000).put("b", 1)
    tof = [0.0] * (8 * 6 * 4)
    valid = [0] * (8 * 6)
    tof[0], tof[5 * 24 + 4 * 2 + 3] = 0.0031, 0.0042  # beacon 1 face 0 rx 0; sphere 1's tx, face 2 rx 3
    valid[0], valid[5 * 6 + 2] = 0x1, 0x8
    s["TofFrame"] = head(Cdr(), 1, 4, 300).put("q", 0).put("q", 300000).put("192d", *tof).put("48B", *valid)
    ready = bytes([1]) + struct.pack("<i", 1000)
    s["RadioPacket"] = (head(Cdr(), 2, 5, 400).put("q", 0).put("B", 0).put("B", 1).put("B", 0x04)
                        .put("H", len(ready)).put("q", 400000).put("64B", *(ready + bytes(64 - len(ready)))))
    s["ValveCommand"] = (head(Cdr(), 1, 6, 500).put("q", 0).put("q", 500).put("H", 0x0003)
                         .put("12i", 20, 20, *([0] * 10)).put("B", 0))
    s["Heartbeat"] = Cdr().put("B", 3).put("I", 7).put("q", 600)
    s["Grant"] = (Cdr().put("B", 1).put("I", 8).put("q", 700).put("I", 1).put("I", 2).put("I", 3).put("I", 4)
                  .put("B", 1).put("q", 0).put("q", 0))
    s["Report"] = (Cdr().put("B", 2).put("I", 9).put("q", 800).put("q", 810).put("q", 900).put("I", 1).put("I", 2)
                   .put("I", 3).put("I", 4).put("B", 0).put("B", 1))
    for name, c in s.items():
        (d / f"{name}.cdr").write_bytes(bytes([TYPES.index(name)]) + b"\x00\x01\x00\x00" + bytes(c.b))


# ---- raw log ------------------------------------------------------------------------------------
def rawlog():
    d = fresh("rawlog")
    def record(t, payload):
        return struct.pack("<HHI", t, len(payload), zlib.crc32(payload)) + payload
    header = json.dumps({"format": "spheres-rawlog/1", "kind": "sensors", "sphere": 1, "seed": 7,
                         "table": "config/tests/example1_waypoints.yaml", "recorder": "make_corpus.py"}).encode()
    start = b"SPHRLOG\n" + struct.pack("<I", len(header)) + header + struct.pack("<I", zlib.crc32(header))
    recs = [
        record(1, struct.pack("<q3d3dB", 1000, 0.01, 0.0, -0.01, 0.001, 0.002, 0.0, 0)),
        record(2, struct.pack("<qb", 1500, 1)),
        record(3, struct.pack("<qH", 1500, 2) + struct.pack("<BBBd", 0, 0, 1, 0.0031) + struct.pack("<BBBd", 6, 5, 3, 0.0012)),
        record(4, struct.pack("<qqH", 2000, 2, 0x0801)),
        record(1, struct.pack("<q3d3dB", 3000, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4)),
    ]
    sensors = start + b"".join(recs) + record(6, struct.pack("<QQ", len(recs), 0))
    truth_header = header.replace(b'"sensors"', b'"truth"')
    truth = (b"SPHRLOG\n" + struct.pack("<I", len(truth_header)) + truth_header +
             struct.pack("<I", zlib.crc32(truth_header)) +
             record(5, struct.pack("<q13d", 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0)) +
             record(6, struct.pack("<QQ", 1, 2)))
    # Mode byte: bit 0 set = the target recomputes the CRCs (fuzz_rawlog.cpp).
    (d / "sensors.raw").write_bytes(b"\x00" + sensors)
    (d / "sensors_fixcrc.raw").write_bytes(b"\x01" + sensors)
    (d / "truth_fixcrc.raw").write_bytes(b"\x01" + truth)
    (d / "cut_short.raw").write_bytes(b"\x01" + sensors[:-20])


# ---- the YAML dictionary: every key of the shipped YAML, and the SCI module names --------------
def dictionary(files):
    keys = set()
    for f in files:
        for line in (ROOT / f).read_text().splitlines():
            line = line.split("#", 1)[0]
            keys.update(re.findall(r"([A-Za-z_][A-Za-z0-9_]*):(?:\s|$)", line))
    words = sorted(keys)
    out = ["# YAML keys of the shipped tables, vehicles and testbeds (tests/fuzz/make_corpus.py).",
           "# libFuzzer -dict: tokens the mutator inserts whole."]
    out += [f'"{w}:"' for w in words]
    out += ['"${"', '"}"', '"repeat"', '"- "', '": "', '"{"', '"["', '"&a "', '"*a"', '"!!"', '"? "']
    (HERE / "yaml.dict").write_text("\n".join(out) + "\n")


def main():
    tables = ["config/tests/example1_waypoints.yaml", "config/tests/example2_formation.yaml",
              "config/tests/example3_triangle.yaml", "config/tests/calibration_survey.yaml",
              "tests/data/exec_pulses.yaml", "tests/data/hil_rejoin.yaml"]
    vehicles = ["config/vehicles/flight.yaml", "config/vehicles/prototype.yaml"]
    testbeds = ["config/testbeds/iss.yaml", "config/testbeds/lab.yaml", "config/testbeds/iss_misplaced.yaml"]
    copy_yaml("table", tables)
    copy_yaml("vehicle", vehicles)
    copy_yaml("testbed", testbeds)
    expressions()
    radio()
    dds_samples()
    rawlog()
    dictionary(tables + vehicles + testbeds)
    for d in sorted(CORPUS.iterdir()):
        sizes = [f.stat().st_size for f in d.iterdir()]
        print(f"{d.name}: {len(sizes)} files, largest {max(sizes)} bytes")


if __name__ == "__main__":
    main()
