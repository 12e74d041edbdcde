#!/usr/bin/env python3
"""Converts a finished run's telemetry (sphere_sim run --out DIR) into one MCAP file that
Foxglove and PlotJuggler open directly.

    .venv/bin/python apps/python/run_to_mcap.py DIR [--out FILE] [--testbed NAME|FILE]

Channels (JSON encoding, Foxglove's well-known schema names, frame "volume" = the test bed's
global frame of the reference, Section 3.2.2: origin at a corner, SI units):
  /sphereN/telemetry  every CSV row as one message, the CSV's column names as keys (plot any column)
  /sphereN/pose       foxglove.PoseInFrame: the true pose (true_* columns), when the run has truth
  /sphereN/estimate   foxglove.PoseInFrame: the PADS estimate (est_*)
  /sphereN/target     foxglove.PoseInFrame: the maneuver's target (tgt_*)
  /tf                 foxglove.FrameTransform volume -> sphereN (true pose)
  /scene              foxglove.SceneUpdate: the volume's edges and the beacons once, then each
                      sphere's shell at its true pose with every row

Message log and publish times are the rows' test-bed time (column `time`) in nanoseconds.
Quaternions: the telemetry's q1..q4 are scalar-last with Theta(q) global -> body (Eq. 3.3); the
same numbers as (x, y, z, w) are the Hamilton body -> global rotation Foxglove expects.

Only the CSV files summary.json lists are read. Errors name the file (and line); exit 2.
"""
import argparse
import csv
import json
import math
import os
import pathlib
import sys

import yaml
from mcap.writer import Writer

ROOT = pathlib.Path(__file__).resolve().parents[2]

VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
POSE = {"type": "object", "properties": {"position": VEC3, "orientation": QUAT}}
COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
SCHEMAS = {
    "foxglove.PoseInFrame": {
        "title": "foxglove.PoseInFrame", "type": "object",
        "properties": {"timestamp": TIME, "frame_id": {"type": "string"}, "pose": POSE},
    },
    "foxglove.FrameTransform": {
        "title": "foxglove.FrameTransform", "type": "object",
        "properties": {"timestamp": TIME, "parent_frame_id": {"type": "string"},
                       "child_frame_id": {"type": "string"}, "translation": VEC3, "rotation": QUAT},
    },
    "foxglove.SceneUpdate": {
        "title": "foxglove.SceneUpdate", "type": "object",
        "properties": {
            "deletions": {"type": "array"},
            "entities": {"type": "array", "items": {
                "type": "object",
                "properties": {
                    "timestamp": TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
                    "lifetime": TIME, "frame_locked": {"type": "boolean"},
                    "spheres": {"type": "array", "items": {"type": "object", "properties": {
                        "pose": POSE, "size": VEC3, "color": COLOR}}},
                    "lines": {"type": "array", "items": {"type": "object", "properties": {
                        "type": {"type": "integer"}, "pose": POSE, "thickness": {"type": "number"},
                        "scale_invariant": {"type": "boolean"},
                        "points": {"type": "array", "items": VEC3}, "color": COLOR}}},
                }}},
        },
    },
}


class ConvertError(Exception):
    pass


def stamp(ns):
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def pose(row, prefix):
    return {"position": {"x": row[prefix + "x"], "y": row[prefix + "y"], "z": row[prefix + "z"]},
            "orientation": {"x": row[prefix + "q1"], "y": row[prefix + "q2"], "z": row[prefix + "q3"],
                            "w": row[prefix + "q4"]}}


IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def load_testbed(name_or_path):
    path = pathlib.Path(name_or_path)
    if not path.suffix:
        path = ROOT / "config" / "testbeds" / (name_or_path + ".yaml")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        lo, hi = doc["volume"]["min"], doc["volume"]["max"]
        beacons = [b["position"] for b in doc.get("beacons", [])]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as e:
        raise ConvertError(f"{path}: not a test bed file ({e})") from e
    return [float(v) for v in lo], [float(v) for v in hi], beacons


def volume_edges(lo, hi):
    corners = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    points = []
    for i, a in enumerate(corners):
        for b in corners[i + 1:]:
            if sum(1 for u, v in zip(a, b) if u != v) == 1:  # the 12 edges differ in one coordinate
                points += [{"x": a[0], "y": a[1], "z": a[2]}, {"x": b[0], "y": b[1], "z": b[2]}]
    return points


def read_rows(path):
    """The CSV's rows as dicts: numbers as floats (ints where the column is whole), phase as text."""
    rows = []
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            for line, raw in enumerate(reader, start=2):
                row = {}
                for key, cell in raw.items():
                    if key is None or cell is None:
                        raise ConvertError(f"{path}:{line}: row has {len(raw)} cells, the header another count")
                    if key == "phase":
                        row[key] = cell
                    elif cell == "":
                        row[key] = None  # a truth column of a row the truth did not reach
                    else:
                        try:
                            v = float(cell)
                        except ValueError as e:
                            raise ConvertError(f"{path}:{line}: column {key}: not a number: {cell!r}") from e
                        row[key] = int(v) if v.is_integer() and "." not in cell and "e" not in cell else v
                rows.append(row)
    except OSError as e:
        raise ConvertError(f"{path}: {e.strerror}") from e
    return rows


def convert(run_dir, out, testbed="iss", shell_diameter=0.2):
    run_dir = pathlib.Path(run_dir)
    summary_path = run_dir / "summary.json"
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
        files = summary["telemetry_files"]
    except OSError as e:
        raise ConvertError(f"{summary_path}: {e.strerror} (not a run folder of sphere_sim run --out)") from e
    except (ValueError, KeyError) as e:
        raise ConvertError(f"{summary_path}: not a run summary ({e})") from e
    lo, hi, beacons = load_testbed(testbed)
    per_sphere = {}
    for name in files:
        path = run_dir / pathlib.Path(name).name  # only files of this folder, as summary.json lists them
        for row in read_rows(path):
            per_sphere.setdefault(int(row["sphere"]), []).append(row)
    with open(out, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="spheres run_to_mcap")
        schema_ids = {n: w.register_schema(name=n, encoding="jsonschema", data=json.dumps(s).encode())
                      for n, s in SCHEMAS.items()}
        row_schema = w.register_schema(name="spheres.TelemetryRow", encoding="jsonschema", data=json.dumps(
            {"title": "spheres.TelemetryRow", "type": "object",
             "description": "one telemetry CSV row; keys are the CSV's column names (README, Telemetry)"}).encode())
        channels = {}

        def channel(topic, schema):
            if topic not in channels:
                channels[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=schema)
            return channels[topic]

        def put(topic, schema, ns, msg):
            w.add_message(channel(topic, schema), log_time=ns, publish_time=ns, data=json.dumps(msg).encode())

        scene = schema_ids["foxglove.SceneUpdate"]
        first = min((r[0]["time"] for r in per_sphere.values() if r), default=0.0)
        ns0 = round(first * 1e9)
        put("/scene", scene, ns0, {"deletions": [], "entities": [
            {"timestamp": stamp(ns0), "frame_id": "volume", "id": "volume", "lifetime": stamp(0),
             "frame_locked": False, "spheres": [],
             "lines": [{"type": 2, "pose": IDENTITY, "thickness": 0.01, "scale_invariant": False,
                        "points": volume_edges(lo, hi), "color": {"r": 0.6, "g": 0.6, "b": 0.6, "a": 1.0}}]},
            {"timestamp": stamp(ns0), "frame_id": "volume", "id": "beacons", "lifetime": stamp(0),
             "frame_locked": False, "lines": [],
             "spheres": [{"pose": {"position": {"x": b[0], "y": b[1], "z": b[2]}, "orientation": IDENTITY["orientation"]},
                          "size": {"x": 0.05, "y": 0.05, "z": 0.05}, "color": {"r": 1.0, "g": 0.8, "b": 0.0, "a": 1.0}}
                         for b in beacons]}]})
        for sphere, rows in sorted(per_sphere.items()):
            for row in rows:
                ns = round(row["time"] * 1e9)
                put(f"/sphere{sphere}/telemetry", row_schema, ns, row)
                for topic, prefix in (("estimate", "est_"), ("target", "tgt_")):
                    put(f"/sphere{sphere}/{topic}", schema_ids["foxglove.PoseInFrame"], ns,
                        {"timestamp": stamp(ns), "frame_id": "volume", "pose": pose(row, prefix)})
                if row.get("true_x") is None:
                    continue
                truth = pose(row, "true_")
                put(f"/sphere{sphere}/pose", schema_ids["foxglove.PoseInFrame"], ns,
                    {"timestamp": stamp(ns), "frame_id": "volume", "pose": truth})
                put("/tf", schema_ids["foxglove.FrameTransform"], ns,
                    {"timestamp": stamp(ns), "parent_frame_id": "volume", "child_frame_id": f"sphere{sphere}",
                     "translation": truth["position"], "rotation": truth["orientation"]})
                put("/scene", scene, ns, {"deletions": [], "entities": [
                    {"timestamp": stamp(ns), "frame_id": "volume", "id": f"sphere{sphere}", "lifetime": stamp(0),
                     "frame_locked": False, "lines": [],
                     "spheres": [{"pose": truth, "size": {"x": shell_diameter, "y": shell_diameter, "z": shell_diameter},
                                  "color": {"r": 0.2, "g": 0.5, "b": 1.0, "a": 0.6}}]}]})
        w.finish()
    return {s: len(r) for s, r in per_sphere.items()}


def main(argv=None):
    p = argparse.ArgumentParser(description="A finished run's telemetry as one MCAP file (Foxglove, PlotJuggler).")
    p.add_argument("run_dir", help="folder of sphere_sim run --out")
    p.add_argument("--out", help="MCAP file to write (default: DIR/run.mcap); refused if it exists")
    p.add_argument("--testbed", default="iss", help="test bed name (config/testbeds) or file, for the scene (default iss)")
    a = p.parse_args(argv)
    out = a.out or os.path.join(a.run_dir, "run.mcap")
    if os.path.lexists(out):
        print(f"error: {out}: exists; remove it or name another --out", file=sys.stderr)
        return 2
    try:
        counts = convert(a.run_dir, out, a.testbed)
    except ConvertError as e:
        print(f"error: {e}", file=sys.stderr)
        if os.path.exists(out):
            os.remove(out)  # no half-written file: it was not there before
        return 2
    for s, n in sorted(counts.items()):
        print(f"sphere {s}: {n} rows")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
