#!/usr/bin/env python3
"""Reads a spheres raw session log (format spheres-rawlog/1, specified in src/core/RAWLOG.md).

Standard library only (struct, json, zlib); numpy is optional (read(path, arrays=True)).

As a script:  python3 apps/read_rawlog.py FILE [FILE...]
  prints a JSON summary per file: the header (the vehicle and testbed YAML texts shortened to
  their size), records per kind, the End record's counts, and the first and last time stamp of
  each kind. A log that cannot be read prints one line "FILE: record at byte OFFSET: what" on
  stderr and exits 2.

As a module:  import read_rawlog; log = read_rawlog.read("out/rec/sphere1.rawlog")
  log["header"] (dict), log["imu"] (list of dicts t_us, accel, gyro, gyro_saturated), log["ir"]
  (t_us, source), log["tof"] (flash_t_us, receptions: list of (tx, face, rx, tof)), log["valves"]
  (issued_us, at_ms, open_mask), log["truth"] (t_us, state: 13 floats [r v q w]), log["end"]
  (written, dropped). Every check of the C++ reader (spheres::record::read_rawlog) is made here too.
"""
import json
import struct
import sys
import zlib

FORMAT = "spheres-rawlog/1"
MAGIC = b"SPHRLOG\n"

IMU, IR, TOF, VALVE, TRUTH, END = 1, 2, 3, 4, 5, 6
KIND = {IMU: "imu", IR: "ir", TOF: "tof", VALVE: "valves", TRUTH: "truth"}
NAME = {IMU: "IMU", IR: "IR", TOF: "ToF", VALVE: "valve", TRUTH: "truth", END: "End"}
TRANSMITTERS, FACES, RECEIVERS, MAX_SPHERES, THRUSTERS = 8, 6, 4, 3, 12

_REC = struct.Struct("<HHI")         # type, payload length, CRC-32 of the payload
_IMU = struct.Struct("<q3d3dB")      # t_us, accel[3], gyro[3], gyro_saturated
_IR = struct.Struct("<qb")           # t_us, source
_TOF_HEAD = struct.Struct("<qH")     # flash_t_us, n
_RECEPTION = struct.Struct("<BBBd")  # tx, face, rx, tof
_VALVE = struct.Struct("<qqH")       # issued_us, at_ms, open_mask
_TRUTH = struct.Struct("<q13d")      # t_us, state[13]
_END = struct.Struct("<QQ")          # written, dropped


class RawLogError(Exception):
    """A log that cannot be read; str() is 'FILE: record at byte OFFSET: what'."""

    def __init__(self, path, offset, what):
        super().__init__(f"{path}: record at byte {offset}: {what}")
        self.path, self.offset, self.what = path, offset, what


def read(path, arrays=False):
    """Reads and checks a whole log; raises RawLogError. arrays=True turns each kind into numpy arrays."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise RawLogError(path, 0, f"cannot open the file: {e.strerror}") from None

    def fail(offset, what):
        raise RawLogError(path, offset, what)

    size = len(data)
    if size < 8 or data[:8] != MAGIC:
        fail(0, 'bad magic: not a spheres raw log (expected "SPHRLOG\\n")')
    if size < 12:
        fail(8, "header length past end of file (truncated)")
    (hlen,) = struct.unpack_from("<I", data, 8)
    if hlen + 16 > size:
        fail(8, f"header length {hlen} past end of file (truncated)")
    text = data[12:12 + hlen]
    (hcrc,) = struct.unpack_from("<I", data, 12 + hlen)
    if zlib.crc32(text) != hcrc:
        fail(12 + hlen, "header CRC mismatch (corrupt)")
    try:
        header = json.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        fail(12, f"header is not JSON: {e}")
    if not isinstance(header, dict):
        fail(12, "header is not a JSON object")
    if "format" not in header:
        fail(12, 'header has no "format"')
    if header["format"] != FORMAT:
        fail(12, f'header format {json.dumps(header["format"])}, expected "{FORMAT}"')

    log = {"path": path, "header": header, "imu": [], "ir": [], "tof": [], "valves": [], "truth": [], "end": None}
    last = {}
    count = 0
    at = 16 + hlen
    while at < size:
        if log["end"] is not None:
            fail(at, f"{size - at} bytes of data after the End record")
        if size - at < _REC.size:
            fail(at, "record header past end of file (truncated)")
        rtype, length, crc = _REC.unpack_from(data, at)
        if size - at - _REC.size < length:
            fail(at, f"record length {length} past end of file (truncated)")
        p = at + _REC.size
        payload = data[p:p + length]
        if zlib.crc32(payload) != crc:
            fail(at, "CRC mismatch (corrupt)")
        if rtype not in NAME:
            fail(at, f"unknown record type {rtype}")

        def expect(want):
            if length != want:
                fail(at, f"{NAME[rtype]} record of {length} bytes, expected {want}")

        if rtype == IMU:
            expect(_IMU.size)
            v = _IMU.unpack(payload)
            rec = {"t_us": v[0], "accel": list(v[1:4]), "gyro": list(v[4:7]), "gyro_saturated": v[7]}
            if rec["gyro_saturated"] > 7:
                fail(at, f"IMU gyro_saturated {rec['gyro_saturated']} has bits beyond the 3 gyros")
            t = rec["t_us"]
        elif rtype == IR:
            expect(_IR.size)
            t_us, source = _IR.unpack(payload)
            if not 0 <= source <= MAX_SPHERES:
                fail(at, f"IR source {source} out of range 0..{MAX_SPHERES}")
            rec, t = {"t_us": t_us, "source": source}, t_us
        elif rtype == TOF:
            if length < _TOF_HEAD.size:
                expect(_TOF_HEAD.size)
            flash, n = _TOF_HEAD.unpack_from(payload, 0)
            expect(_TOF_HEAD.size + _RECEPTION.size * n)
            receptions = []
            for k in range(n):
                tx, face, rx, tof = _RECEPTION.unpack_from(payload, _TOF_HEAD.size + _RECEPTION.size * k)
                if tx >= TRANSMITTERS:
                    fail(at, f"ToF reception {k}: transmitter {tx} out of range 0..{TRANSMITTERS - 1}")
                if face >= FACES:
                    fail(at, f"ToF reception {k}: face {face} out of range 0..{FACES - 1}")
                if rx >= RECEIVERS:
                    fail(at, f"ToF reception {k}: receiver {rx} out of range 0..{RECEIVERS - 1}")
                receptions.append((tx, face, rx, tof))
            rec, t = {"flash_t_us": flash, "receptions": receptions}, flash
        elif rtype == VALVE:
            expect(_VALVE.size)
            issued, at_ms, mask = _VALVE.unpack(payload)
            if mask >> THRUSTERS:
                fail(at, f"valve open_mask {mask} has bits beyond the 12 thrusters")
            rec, t = {"issued_us": issued, "at_ms": at_ms, "open_mask": mask}, issued
        elif rtype == TRUTH:
            expect(_TRUTH.size)
            v = _TRUTH.unpack(payload)
            rec, t = {"t_us": v[0], "state": list(v[1:])}, v[0]
        else:  # END
            expect(_END.size)
            written, dropped = _END.unpack(payload)
            if written != count:
                fail(at, f"End record counts {written} records, the file holds {count}")
            log["end"] = {"written": written, "dropped": dropped}
            at = p + length
            continue
        kind = KIND[rtype]
        if kind in last and t < last[kind]:
            fail(at, f"{NAME[rtype]} time {t} us before the previous one ({last[kind]} us): time went backwards")
        last[kind] = t
        log[kind].append(rec)
        count += 1
        at = p + length
    if log["end"] is None:
        fail(size, "no End record: the log was cut short")
    if arrays:
        _to_arrays(log)
    return log


def _to_arrays(log):
    import numpy as np  # optional: only for arrays=True

    imu = log["imu"]
    log["imu"] = {
        "t_us": np.array([r["t_us"] for r in imu], dtype=np.int64),
        "accel": np.array([r["accel"] for r in imu], dtype=float).reshape(-1, 3),
        "gyro": np.array([r["gyro"] for r in imu], dtype=float).reshape(-1, 3),
        "gyro_saturated": np.array([r["gyro_saturated"] for r in imu], dtype=np.uint8),
    }
    ir = log["ir"]
    log["ir"] = {"t_us": np.array([r["t_us"] for r in ir], dtype=np.int64),
                 "source": np.array([r["source"] for r in ir], dtype=np.int8)}
    valves = log["valves"]
    log["valves"] = {k: np.array([r[k] for r in valves], dtype=np.int64) for k in ("issued_us", "at_ms", "open_mask")}
    truth = log["truth"]
    log["truth"] = {"t_us": np.array([r["t_us"] for r in truth], dtype=np.int64),
                    "state": np.array([r["state"] for r in truth], dtype=float).reshape(-1, 13)}
    # ToF stays a list of frames; each frame's receptions become an (n, 4) array [tx, face, rx, tof].
    for r in log["tof"]:
        r["receptions"] = np.array(r["receptions"], dtype=float).reshape(-1, 4)


def summary(log):
    """The script's output for one log: header (YAML texts shortened), counts, End, time spans."""
    header = json.loads(json.dumps(log["header"]))
    for key in ("vehicle", "testbed"):
        part = header.get(key)
        if isinstance(part, dict) and isinstance(part.get("yaml"), str):
            part["yaml"] = f"<{len(part['yaml'].encode('utf-8'))} bytes>"
    stamp = {"imu": "t_us", "ir": "t_us", "tof": "flash_t_us", "valves": "issued_us", "truth": "t_us"}
    out = {"path": log["path"], "header": header, "counts": {}, "first_us": {}, "last_us": {},
           "written": log["end"]["written"], "dropped": log["end"]["dropped"]}
    for kind, key in stamp.items():
        recs = log[kind]
        out["counts"][kind] = len(recs)
        if recs:
            out["first_us"][kind] = recs[0][key]
            out["last_us"][kind] = recs[-1][key]
    return out


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) >= 2 else 2
    result = []
    for path in argv[1:]:
        try:
            result.append(summary(read(path)))
        except RawLogError as e:
            print(e, file=sys.stderr)
            return 2
    print(json.dumps(result[0] if len(result) == 1 else result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
