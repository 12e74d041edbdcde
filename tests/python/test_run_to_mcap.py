"""apps/python/run_to_mcap.py: a run's telemetry as MCAP, read back with the mcap library's own
reader and compared with the CSV files, read here with the csv module (not the converter's code)."""
import csv
import json
import os
import pathlib
import subprocess
import sys

import pytest
from mcap.reader import make_reader

SOURCE = pathlib.Path(os.environ["SPHERES_SOURCE_DIR"])
SPHERE_SIM = os.environ["SPHERE_SIM"]
CONVERT = SOURCE / "apps" / "python" / "run_to_mcap.py"


def convert(*args):
    return subprocess.run([sys.executable, str(CONVERT), *map(str, args)], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """Example 3 (three spheres) flown once, converted once."""
    d = tmp_path_factory.mktemp("ex3")
    out = d / "run"
    subprocess.run([SPHERE_SIM, "run", str(SOURCE / "config/tests/example3_triangle.yaml"), "--quiet", "--out", str(out)],
                   check=True, capture_output=True, timeout=300)
    r = convert(out, "--out", d / "ex3.mcap")
    assert r.returncode == 0, r.stderr
    with open(d / "ex3.mcap", "rb") as f:
        reader = make_reader(f)
        messages = [(schema, channel, message) for schema, channel, message in reader.iter_messages()]
    rows = {}
    for path in sorted(out.glob("sphere*_test*.csv")):
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                rows.setdefault(int(row["sphere"]), []).append(row)
    return messages, rows


def by_topic(messages, topic):
    return [(s, c, json.loads(m.data), m) for s, c, m in messages if c.topic == topic]


def test_every_row_is_a_message_with_the_csv_values(run):
    messages, rows = run
    assert sorted(rows) == [1, 2, 3]
    for sphere, csv_rows in rows.items():
        got = by_topic(messages, f"/sphere{sphere}/telemetry")
        assert len(got) == len(csv_rows) > 100
        for (schema, channel, msg, raw), row in zip(got, csv_rows):
            assert channel.message_encoding == "json"
            assert schema.encoding == "jsonschema"
            assert set(msg) == set(row)  # every column, by its CSV name
            for key, cell in row.items():
                if key == "phase":
                    assert msg[key] == cell
                elif cell == "":
                    assert msg[key] is None
                else:
                    assert float(msg[key]) == float(cell), key  # exact: the CSV holds round-trip digits
            assert raw.log_time == round(float(row["time"]) * 1e9)
        times = [raw.log_time for _, _, _, raw in got]
        assert times == sorted(times)


def test_poses_transforms_and_scene_follow_the_truth(run):
    messages, rows = run
    for sphere, csv_rows in rows.items():
        truth_rows = [r for r in csv_rows if r["true_x"] != ""]
        assert len(truth_rows) > 100
        poses = by_topic(messages, f"/sphere{sphere}/pose")
        assert len(poses) == len(truth_rows)
        for (schema, _, msg, _), row in zip(poses, truth_rows):
            assert schema.name == "foxglove.PoseInFrame"
            assert msg["frame_id"] == "volume"
            p, q = msg["pose"]["position"], msg["pose"]["orientation"]
            assert [p["x"], p["y"], p["z"]] == [float(row[k]) for k in ("true_x", "true_y", "true_z")]
            assert [q["x"], q["y"], q["z"], q["w"]] == [float(row[k]) for k in ("true_q1", "true_q2", "true_q3", "true_q4")]
        targets = by_topic(messages, f"/sphere{sphere}/target")
        assert len(targets) == len(csv_rows)
        assert [t[2]["pose"]["position"]["x"] for t in targets] == [float(r["tgt_x"]) for r in csv_rows]
        estimates = by_topic(messages, f"/sphere{sphere}/estimate")
        assert [e[2]["pose"]["position"]["y"] for e in estimates] == [float(r["est_y"]) for r in csv_rows]
    tf = by_topic(messages, "/tf")
    assert tf and all(t[0].name == "foxglove.FrameTransform" and t[2]["parent_frame_id"] == "volume" for t in tf)
    assert {t[2]["child_frame_id"] for t in tf} == {"sphere1", "sphere2", "sphere3"}
    assert len(tf) == sum(1 for rs in rows.values() for r in rs if r["true_x"] != "")
    scene = by_topic(messages, "/scene")
    assert scene[0][0].name == "foxglove.SceneUpdate"
    first = {e["id"]: e for e in scene[0][2]["entities"]}
    assert len(first["volume"]["lines"][0]["points"]) == 24  # the 12 edges of the 2 m cube
    xs = {p["x"] for p in first["volume"]["lines"][0]["points"]}
    assert xs == {0.0, 2.0}
    assert len(first["beacons"]["spheres"]) == 5  # config/testbeds/iss.yaml's five beacons


def test_bad_input_is_refused_naming_the_file_and_writes_nothing(tmp_path):
    out = tmp_path / "x.mcap"
    r = convert(tmp_path / "nowhere", "--out", out)
    assert r.returncode == 2
    assert "nowhere/summary.json" in r.stderr and r.stderr.startswith("error: ")
    assert not out.exists()
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text('{"telemetry_files": ["sphere1_test1_1.csv"]}')
    (run / "sphere1_test1_1.csv").write_text("time,sphere,phase,est_x\n0.1,1,test,oops\n")
    r = convert(run, "--out", out)
    assert r.returncode == 2
    assert "sphere1_test1_1.csv:2: column est_x: not a number" in r.stderr
    assert not out.exists()
    out.write_text("keep")
    r = convert(run, "--out", out)
    assert r.returncode == 2 and "exists" in r.stderr
    assert out.read_text() == "keep"
